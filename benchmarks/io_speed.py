"""IO speed: loading a full MERL file, and synthesising 1e6 samples with data_synth.

Run: ``python benchmarks/io_speed.py`` (writes ``benchmarks/results/io_speed.md``).

Each timing is the best of ``REPEATS`` runs after one warm-up run (the warm-up
pays for JIT compilation and the once-per-process MERL cell-centre grid; it is
reported separately). Side by side in the same process:

- MERL, to a table: ``brdffit.read_merl`` (checks header, size, finiteness, applies
  the scales) vs a plain numpy reader (``np.fromfile`` + reshape + scale, the
  equivalent of BRDFRead.cpp) and a ``struct.unpack`` reader.
- MERL, to samples: ``brdffit.load(path)`` (valid cells -> ``Samples`` with
  cell-centre directions) vs the numpy reader followed by the valid-cell mask.
- Synthesis: ``data_synth.synthesize(model, data_synth.uniform(1e6), noise=0.01)``
  vs the jitted model alone on the same directions plus numpy Gaussian noise.
"""

from __future__ import annotations

import datetime
import os
import platform
import struct
import sys
import tempfile
import time

import jax

jax.config.update("jax_enable_x64", True)

import equinox as eqx  # noqa: E402
import jax.numpy as jnp  # noqa: E402
import numpy as np  # noqa: E402

import brdffit  # noqa: E402

REPEATS = 5
N_SYNTH = 1_000_000
SCALE = np.array([1.0 / 1500, 1.15 / 1500, 1.66 / 1500])[:, None, None, None]


def numpy_reader(path) -> np.ndarray:
    """The baseline: what BRDFRead.cpp does, in numpy."""
    with open(path, "rb") as fh:
        dims = np.fromfile(fh, "<i4", 3)
        assert int(np.prod(dims)) == 1_458_000
        raw = np.fromfile(fh, "<f8", 3 * 1_458_000)
    return raw.reshape(3, 90, 90, 180) * SCALE


def struct_reader(path) -> np.ndarray:
    with open(path, "rb") as fh:
        blob = fh.read()
    dims = struct.unpack_from("<3i", blob, 0)
    assert dims[0] * dims[1] * dims[2] == 1_458_000
    raw = struct.unpack_from(f"<{3 * 1_458_000}d", blob, 12)
    return np.asarray(raw).reshape(3, 90, 90, 180) * SCALE


def numpy_valid_cells(path) -> np.ndarray:
    t = numpy_reader(path).reshape(3, -1)
    return t[:, np.all(t >= 0, axis=0)].T


def timed(fn, *args):
    t0 = time.perf_counter()
    out = fn(*args)
    jax.block_until_ready(jax.tree_util.tree_leaves(out))
    return time.perf_counter() - t0, out


def best(fn, *args, repeats=REPEATS):
    warm, out = timed(fn, *args)
    return warm, min(timed(fn, *args)[0] for _ in range(repeats)), out


def main() -> int:
    model = brdffit.CookTorrance(kd=np.array([0.1, 0.2, 0.3]), ks=0.6, m=0.3, eta=1.5)
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        path = os.path.join(tmp, "ct.binary")
        warm_w, t_w, _ = best(brdffit.save, model, path, repeats=2)
        rows.append(("MERL write from a model (`save(model, .binary)`)", warm_w, t_w, None, None))
        w0, t_np, ref = best(numpy_reader, path)
        _, t_st, _ = best(struct_reader, path, repeats=2)
        w1, t_rd, ours = best(brdffit.read_merl, path)
        assert np.allclose(ours, ref, rtol=0, atol=0)
        rows.append(("MERL -> table: `read_merl`", w1, t_rd, t_np, "numpy reader"))
        rows.append(("MERL -> table: struct.unpack reader", None, t_st, t_np, "numpy reader"))
        _, t_nv, ref_valid = best(numpy_valid_cells, path)
        w2, t_ld, s = best(brdffit.load, path)
        rows.append(
            (f"MERL -> Samples: `load` ({len(s):,} valid cells)", w2, t_ld, t_nv, "numpy + mask")
        )
        w3, t_tab, _ = best(lambda p: brdffit.load(p, table=True), path)
        rows.append(("MERL -> `MerlTable`: `load(table=True)`", w3, t_tab, t_np, "numpy reader"))

    synth_row = None
    try:
        import data_synth

        geom = data_synth.uniform(N_SYNTH, seed=0)
        wg, tg, _ = best(data_synth.uniform, N_SYNTH, 0, repeats=2)
        ws, ts, out = best(
            lambda: data_synth.synthesize(model, geom, noise=0.01, seed=0), repeats=3
        )
        assert len(out) == N_SYNTH
        wi, wo = jnp.asarray(geom[0]), jnp.asarray(geom[1])
        f = eqx.filter_jit(lambda m, a, b: m(a, b))
        rng = np.random.default_rng(0)

        def baseline():
            v = np.asarray(f(model, wi, wo))
            return v * (1 + 0.01 * rng.standard_normal(v.shape))

        _, tb, _ = best(baseline, repeats=3)
        rows.append((f"`data_synth.uniform({N_SYNTH:.0e})` geometry", wg, tg, None, None))
        rows.append(
            (
                f"`data_synth.synthesize` {N_SYNTH:.0e} samples, 1% noise",
                ws,
                ts,
                tb,
                "jitted model + numpy noise",
            )
        )
    except ImportError as exc:  # pragma: no cover - data_synth ships with the project
        synth_row = f"data_synth not importable: {exc}"

    lines = [
        "# io_speed: MERL load and data_synth throughput",
        "",
        f"- date: {datetime.datetime.now(datetime.UTC):%Y-%m-%d %H:%M} UTC",
        f"- machine: {platform.machine()}, `os.cpu_count()` = {os.cpu_count()} "
        "(shared with other jobs while measured)",
        f"- python {sys.version.split()[0]}, jax {jax.__version__} on "
        f"{jax.devices()[0].platform}, numpy {np.__version__}, float64 (x64 on)",
        f"- method: best of {REPEATS} (writes: 2, synthesis: 3) after one warm-up run; "
        "the warm-up column includes JIT compilation and the once-per-process cell grid.",
        "- the MERL file is a full 34,992,012-byte table written from a CookTorrance model, "
        "in a temporary folder (page cache warm after the first read).",
        "",
        "| task | warm-up (s) | best (s) | baseline (s) | baseline | ours / baseline |",
        "|---|---:|---:|---:|---|---:|",
    ]
    for name, warm, t, tb, bname in rows:
        w = "" if warm is None else f"{warm:.3f}"
        b = "" if tb is None else f"{tb:.3f}"
        r = "" if tb is None else f"{t / tb:.2f}"
        lines.append(f"| {name} | {w} | {t:.3f} | {b} | {bname or ''} | {r} |")
    if synth_row:
        lines += ["", synth_row]
    text = "\n".join(lines) + "\n"
    out = os.path.join(os.path.dirname(os.path.abspath(__file__)), "results", "io_speed.md")
    os.makedirs(os.path.dirname(out), exist_ok=True)
    with open(out + ".tmp", "w") as fh:
        fh.write(text)
    os.replace(out + ".tmp", out)
    print(text)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
