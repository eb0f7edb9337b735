"""What the colour channels cost: ggx-conductor with one channel and with three, against Mitsuba.

eval_throughput.md section 4 finds that XLA compiles brdffit's three-channel kernels to
several loops over the pairs where Dr.Jit compiles one. This benchmark separates the
channels from the rest, on the same float32 pairs in one process, the variants alternating,
best of ``REPEATS``:

- brdffit ``GGXConductor`` with one channel (scalar ``eta``, ``k``; output ``(N, 1)``);
- the same model with gold's three channels (output ``(N, 3)``), as ``model(wi, wo)``;
- the same three channels with the directions broadcast per channel and the model
  vmapped over the channels, so that every channel is its own evaluation of the
  one-channel kernel (the per-pair part computed three times, in one loop);
- Mitsuba 3's ``roughconductor`` (GGX) with gold's ``eta`` and ``k``, ``llvm_ad_rgb``,
  one vectorised ``eval`` (its RGB variant always evaluates three channels).

With each brdffit kernel: the fusions of its compiled HLO (total / over the pairs).

Run: ``.venv/bin/python benchmarks/eval_channels.py``; writes
``benchmarks/results/eval_channels.md``. Without Mitsuba's LLVM variant its row is left out.
"""

from __future__ import annotations

import os
import pathlib
import platform
import sys
import time

import jax
import jax.numpy as jnp
import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import eval_throughput as E  # noqa: E402  (the pairs, gold's n and k, fusion counts)

import brdffit as bf  # noqa: E402

N = 4_000_000
REPEATS = 7
RESULTS = pathlib.Path(__file__).resolve().parent / "results" / "eval_channels.md"


@jax.jit
def per_channel(model, wi, wo):
    """Each channel its own one-channel evaluation: directions broadcast over channels."""
    c = model.eta.shape[0]
    a = jnp.broadcast_to(wi[None], (c, *wi.shape))
    b = jnp.broadcast_to(wo[None], (c, *wo.shape))

    def one(a, b, eta, k):
        return model.replace(eta=eta, k=k)(a, b)[:, 0]

    return jax.vmap(one, out_axes=1)(a, b, model.eta, model.k)


def mitsuba_run(a: np.ndarray, b: np.ndarray):
    """eval_throughput's blocking ``roughconductor`` eval on the pairs (gold's ``eta`` and
    ``k``), or ``None`` without LLVM."""
    variant, _ = E.mitsuba_variant()
    if variant != "llvm_ad_rgb":
        return None
    return E._mitsuba_runs(a, b)["ggx-conductor: Mitsuba roughconductor"]


def main() -> int:
    wi, wo = E.random_pairs(N)
    a, b = wi.astype(np.float32), wo.astype(np.float32)
    ja, jb = jax.device_put(a), jax.device_put(b)
    gold = E.in_dtype(bf.GGXConductor(E.M, E.N_GOLD, E.K_GOLD), np.float32)
    one = E.in_dtype(bf.GGXConductor(E.M, E.N_GOLD[1], E.K_GOLD[1]), np.float32)
    kernels = {
        "brdffit, one channel: model(wi, wo)": (E.jax_eval, one),
        "brdffit, three channels: model(wi, wo)": (E.jax_eval, gold),
        "brdffit, three channels: one evaluation per channel": (per_channel, gold),
    }
    # the per-channel form computes the same function
    ref = np.asarray(E.jax_eval(gold, ja[:100_000], jb[:100_000]))
    alt = np.asarray(per_channel(gold, ja[:100_000], jb[:100_000]))
    assert E.max_rel(alt, ref) < 1e-4, E.max_rel(alt, ref)

    runs = {k: (lambda f=f, m=m: jax.block_until_ready(f(m, ja, jb))) for k, (f, m) in
            kernels.items()}
    mi_run = mitsuba_run(a, b)
    if mi_run is not None:
        runs["Mitsuba roughconductor (llvm_ad_rgb), three channels"] = mi_run
    for run in runs.values():
        run()  # compile, warm up
    best = dict.fromkeys(runs, np.inf)
    load_before = os.getloadavg()
    for _ in range(REPEATS):
        for k, run in runs.items():
            t = time.perf_counter()
            run()
            best[k] = min(best[k], time.perf_counter() - t)
    load_after = os.getloadavg()
    fusions = {k: E.count_fusions(f, m, ja, jb) for k, (f, m) in kernels.items()}

    mi_key = next((k for k in runs if k.startswith("Mitsuba")), None)
    lines = [
        "# What the colour channels cost (ggx-conductor, float32)",
        "",
        "`benchmarks/eval_channels.py` (see its docstring). "
        f"N = {N:.0e} uniform pairs on the upper hemisphere, best of {REPEATS}, the rows "
        "alternating in one process, JAX's default threading; inputs already on the device "
        "(Dr.Jit arrays for Mitsuba). brdffit returns `f`, Mitsuba `f cos theta_i`.",
        "",
        f"- machine: `os.cpu_count()` = {os.cpu_count()}, {platform.machine()}, "
        f"{E.cpu_name()}, CPython {platform.python_version()}; jax {jax.__version__}",
        "- load average (1, 5, 15 min) before: "
        + ", ".join(f"{x:.2f}" for x in load_before)
        + "; after: "
        + ", ".join(f"{x:.2f}" for x in load_after),
        "",
        "| kernel | fusions (total / over the pairs) | ms | M pairs/s | vs Mitsuba |",
        "|---|---|---:|---:|---:|",
    ]
    for k, t in best.items():
        fu = f"{fusions[k][0]} / {fusions[k][1]}" if k in fusions else "-"
        ratio = f"{best[mi_key] / t:.2f}x" if mi_key else "-"
        lines.append(f"| {k} | {fu} | {t * 1e3:.1f} | {N / t / 1e6:.1f} | {ratio} |")
    lines += ["", "Ratio above 1: faster than Mitsuba's `roughconductor` in this run.", ""]
    k1, k3, kc = kernels
    t1, t3, tc = best[k1], best[k3], best[kc]
    lines += [
        "## Findings",
        "",
        f"- **Three channels cost {t3 / t1:.1f}x one** in brdffit's kernel (XLA: "
        f"{fusions[k3][1]} loops over the pairs against {fusions[k1][1]}). The per-pair part "
        "(the half vector's norm, then D G) is computed once, each in a loop that writes it "
        "to memory, and the per-channel Fresnel term reads both back in a third loop.",
        f"- **One loop for the three channels**, the per-pair part computed again per channel: "
        f"{tc / t1:.1f}x one channel, {t3 / tc:.2f}x the speed of the default kernel.",
    ]
    if mi_key:
        lines.append(
            f"- **Mitsuba** evaluates the three channels in one LLVM kernel that computes the "
            f"per-pair part once: {best[mi_key] / t1:.1f}x brdffit's one-channel time; brdffit's "
            f"default three-channel kernel runs at {best[mi_key] / t3:.2f}x its speed."
        )
    lines.append("")
    tmp = RESULTS.with_suffix(".md.tmp")
    tmp.write_text("\n".join(lines))
    tmp.replace(RESULTS)
    print("\n".join(lines))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
