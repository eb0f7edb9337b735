"""Cook-Torrance evaluation throughput: jitted JAX (float32, float64) vs plain numpy.

The model is ``CookTorrance(kd, ks, m, eta)`` with Beckmann D, V-cavity G and the
full dielectric Fresnel term, RGB parameters, evaluated on N random direction
pairs in the upper hemisphere (N = 1e6 and 1e7). The baseline is the same
formula written in plain vectorised numpy (it lives only in this file). Both
are checked to agree before anything is timed.

Timing: wall clock (``time.perf_counter``) of one full evaluation, best of
``REPEATS`` runs after a warm-up call (so JAX compilation is excluded); JAX
results are waited for with ``block_until_ready``. The compiled HLO of the
jitted kernel is inspected and its fusions counted.

Run: ``.venv/bin/python benchmarks/eval_throughput.py`` (writes
``benchmarks/results/eval_throughput.md``).
"""

from __future__ import annotations

import os
import pathlib
import platform
import re
import sys
import time

import jax

jax.config.update("jax_enable_x64", True)  # float64 must be available; float32 runs in float32

import jax.numpy as jnp  # noqa: E402
import numpy as np  # noqa: E402

import brdffit as bf  # noqa: E402

SIZES = (1_000_000, 10_000_000)
REPEATS = {1_000_000: 7, 10_000_000: 3}
KD = np.array([0.05, 0.10, 0.20])
KS = np.array([0.60, 0.50, 0.40])
M = 0.2
ETA = np.array([1.5, 2.2, 3.1])
RESULTS = pathlib.Path(__file__).resolve().parent / "results" / "eval_throughput.md"


def numpy_cook_torrance(wi, wo, kd, ks, m, eta):
    """REFERENCE §2 Cook-Torrance (Beckmann, V-cavity, dielectric F) in plain numpy.

    ``wi``, ``wo``: (N, 3) unit vectors in the local frame; returns f (N, C) in sr^-1.
    """
    ix, iy, iz = wi[:, 0], wi[:, 1], wi[:, 2]
    ox, oy, oz = wo[:, 0], wo[:, 1], wo[:, 2]
    above = (iz > 0) & (oz > 0)
    hx, hy, hz = ix + ox, iy + oy, iz + oz
    norm = np.sqrt(hx * hx + hy * hy + hz * hz)
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        ch = hz / norm  # cos theta_h
        cd = (ix * hx + iy * hy + iz * hz) / norm  # wo.h = wi.h
        c2 = ch * ch
        d = np.exp(-(1 - c2) / (c2 * m * m)) / (np.pi * m * m * c2 * c2)  # Beckmann
        g = np.minimum(1.0, np.minimum(2 * ch * oz / cd, 2 * ch * iz / cd))  # V-cavity
        spec = d * g / (4 * iz * oz)
        c = cd[:, None]
        gg = np.sqrt(eta * eta + c * c - 1)
        fr = (
            0.5
            * (gg - c) ** 2
            / (gg + c) ** 2
            * (1 + ((c * (gg + c) - 1) / (c * (gg - c) + 1)) ** 2)
        )  # dielectric Fresnel
        f = kd / np.pi + ks * fr * spec[:, None]
    return np.where(above[:, None], f, 0.0).astype(wi.dtype, copy=False)


@jax.jit
def jax_eval(model, wi, wo):
    return model(wi, wo)


def random_pairs(n: int, seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """Uniform directions on the upper hemisphere, float64, shape (n, 3) each."""
    rng = np.random.default_rng(seed)
    out = []
    for _ in range(2):
        v = rng.normal(size=(n, 3))
        v[:, 2] = np.abs(v[:, 2])
        out.append(v / np.linalg.norm(v, axis=1, keepdims=True))
    return out[0], out[1]


def best_time(fn, repeats: int) -> float:
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return min(times)


def count_fusions(model, wi, wo) -> tuple[int, int, str]:
    """(fusions in the entry computation, of them over the N pairs, fusion kinds)."""
    text = jax_eval.lower(model, wi, wo).compile().as_text()
    entry = text[text.index("ENTRY") :]
    fusions = re.findall(r"= (\S+) fusion\(.*?kind=(\w+)", entry)
    n = wi.shape[0]
    per_pair = [s for s, _ in fusions if re.search(rf"\[{n}[\],]", s)]
    kinds = sorted({k for _, k in fusions})
    return len(fusions), len(per_pair), ", ".join(kinds)


def model_in(dtype) -> bf.CookTorrance:
    return jax.tree_util.tree_map(lambda x: jnp.asarray(x, dtype), bf.CookTorrance(KD, KS, M, ETA))


def verify(wi: np.ndarray, wo: np.ndarray) -> dict[str, float]:
    """Max relative differences jax vs numpy on the given pairs (asserted small)."""
    ref = numpy_cook_torrance(wi, wo, KD, KS, M, ETA)
    out = {}
    for dtype, tol in ((np.float64, 1e-10), (np.float32, 1e-3)):
        got = np.asarray(jax_eval(model_in(dtype), wi.astype(dtype), wo.astype(dtype)))
        ref_d = numpy_cook_torrance(
            wi.astype(dtype), wo.astype(dtype), KD.astype(dtype), KS.astype(dtype), dtype(M), ETA
        )
        assert np.all(np.isfinite(got)), "non-finite jax output"
        rel = float(np.max(np.abs(got - ref) / np.maximum(np.abs(ref), 1e-30)))
        rel_same = float(np.max(np.abs(got - ref_d) / np.maximum(np.abs(ref_d), 1e-30)))
        assert rel < tol, f"jax {np.dtype(dtype).name} differs from numpy: {rel:.3g}"
        out[np.dtype(dtype).name] = (rel, rel_same)
    return out


def main() -> int:
    loads = [os.getloadavg()]
    wi, wo = random_pairs(SIZES[-1])
    agreement = verify(wi[:200_000], wo[:200_000])
    rows = []
    fusion_info = {}
    for n in SIZES:
        for dtype in (np.float32, np.float64):
            name = np.dtype(dtype).name
            a, b = wi[:n].astype(dtype), wo[:n].astype(dtype)
            kd, ks, eta = KD.astype(dtype), KS.astype(dtype), ETA.astype(dtype)
            t_np = best_time(lambda: numpy_cook_torrance(a, b, kd, ks, dtype(M), eta), REPEATS[n])
            model = model_in(dtype)
            ja, jb = jax.device_put(a), jax.device_put(b)
            jax_eval(model, ja, jb).block_until_ready()  # compile and warm up
            t_jax = best_time(lambda: jax_eval(model, ja, jb).block_until_ready(), REPEATS[n])
            if n == SIZES[0]:
                fusion_info[name] = count_fusions(model, ja, jb)
            rows.append((n, name, t_np, t_jax))
            print(
                f"N={n:>9,d} {name}: numpy {t_np * 1e3:9.1f} ms   jax {t_jax * 1e3:9.1f} ms   "
                f"ratio {t_np / t_jax:5.1f}x",
                file=sys.stderr,
            )
    loads.append(os.getloadavg())
    write_results(rows, fusion_info, agreement, loads)
    return 0


def write_results(rows, fusion_info, agreement, loads) -> None:
    lines = [
        "# Cook-Torrance evaluation throughput",
        "",
        "`benchmarks/eval_throughput.py`: `CookTorrance(kd, ks, m=0.2, eta)` with Beckmann D,",
        "V-cavity G and the full dielectric Fresnel term, RGB parameters (output `(N, 3)`),",
        "on N uniform random direction pairs in the upper hemisphere. Baseline: the same",
        "formula in plain vectorised numpy, in the same dtype. Wall clock of one full",
        "evaluation, best of 7 (N = 1e6) or 3 (N = 1e7) runs after a warm-up call (JAX",
        "compilation excluded; `block_until_ready`). Inputs already in memory (JAX: on device).",
        "",
        f"- machine: `os.cpu_count()` = {os.cpu_count()}, {platform.machine()}, "
        f"{platform.python_implementation()} {platform.python_version()}",
        f"- jax {jax.__version__} ({jax.default_backend()}), numpy {np.__version__}",
        f"- load average (1, 5, 15 min) before: {', '.join(f'{x:.2f}' for x in loads[0])}; "
        f"after: {', '.join(f'{x:.2f}' for x in loads[1])}",
        "",
        "| N | dtype | numpy [ms] | jax jit [ms] | jax / numpy speed-up | jax [M pairs/s] |",
        "|---:|---|---:|---:|---:|---:|",
    ]
    for n, name, t_np, t_jax in rows:
        lines.append(
            f"| {n:.0e} | {name} | {t_np * 1e3:.1f} | {t_jax * 1e3:.1f} | "
            f"{t_np / t_jax:.1f}x | {n / t_jax / 1e6:.1f} |"
        )
    lines += [
        "",
        "Agreement before timing (200,000 pairs; max relative difference, jax vs numpy float64 /",
        "jax vs numpy in the same dtype):",
        "",
    ]
    for name, (rel, rel_same) in agreement.items():
        lines.append(f"- jax {name}: {rel:.2e} / {rel_same:.2e}")
    lines += [
        "",
        "Compiled HLO (`jax.jit(...).lower(...).compile().as_text()`, N = 1e6), fusions in the",
        "entry computation (total / looping over the N pairs / kinds):",
        "",
    ]
    for name, (total, per_pair, kinds) in fusion_info.items():
        lines.append(f"- {name}: {total} fusions, {per_pair} over the pairs ({kinds})")
    lines += [
        "",
        "The loops over the pairs are: the horizon mask, `|wi + wo|`, the channel-independent",
        "specular factor `D G / (4 cos_i cos_o)`, and the per-channel Fresnel and sum that",
        "writes the `(N, 3)` output (one concatenate fusion); the remaining fusion is a scalar",
        "(`log(pi m^2)`). The kernel reads `wi` and `wo` as separate x, y, z components",
        "(structure of arrays) and forms no `(N, 3)` reduction. Evaluating the channels as",
        "`(N,)` arrays stacked last, instead of broadcasting `(N, 1)` against `(C,)`, made the",
        "float32 kernel 2-4x faster in side-by-side runs on this machine (1e6 pairs: 37 ms vs",
        "9 ms, and 11.5 ms vs 5.1 ms in a second run; the earlier form compiled to 3 loops but",
        "the last one, over the interleaved `(N, 3)` layout, did not vectorise well).",
        "",
        "Caveat: the machine is shared; other processes ran during the measurement (see the",
        "load average above), so absolute times are noisy. The ratios come from one run in",
        "which numpy and jax alternate for each size.",
        "",
    ]
    RESULTS.parent.mkdir(parents=True, exist_ok=True)
    tmp = RESULTS.with_suffix(".md.tmp")
    tmp.write_text("\n".join(lines))
    os.replace(tmp, RESULTS)
    print(f"wrote {RESULTS}", file=sys.stderr)


if __name__ == "__main__":
    raise SystemExit(main())
