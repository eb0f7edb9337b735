"""Speed/accuracy trade of the shading modes: time after compilation and error against exact.

For each mode (flat, gouraud, phong) at sizes 128, 256 and 512 and UV-sphere
tessellations K = 8, 16, 32, 64, render a glossy Cook-Torrance sphere
(kd 0.1, ks 0.9, m 0.1, eta 1.5) in the default scene in float32, and report

- the median wall time of repeated renders after a first (compiling) call,
- its ratio to the ``exact`` ray-cast mode at the same size (the baseline),
- the relative RMS error against ``exact`` over the pixels ``exact`` lights.

Writes ``benchmarks/results/render_tradeoff.md`` and ``render_tradeoff.png``.
Run: ``python benchmarks/render_tradeoff.py`` (about 3 minutes on 2 cores).
"""

from __future__ import annotations

import os
import platform
import statistics
import sys
import time

import jax
import numpy as np
from tqdm import tqdm

import brdffit as bf
from brdffit.render import SHADERS

SIZES = (128, 256, 512)
TESSELLATIONS = (8, 16, 32, 64)
MODES = ("flat", "gouraud", "phong")
MODEL = bf.CookTorrance(kd=0.1, ks=0.9, m=0.1, eta=1.5)
HERE = os.path.dirname(os.path.abspath(__file__))


def timed(fn, repeats: int) -> tuple[float, np.ndarray]:
    """Median seconds of ``repeats`` calls after one warm-up (compiling) call."""
    out = jax.block_until_ready(fn())
    times = []
    for _ in range(repeats):
        t = time.perf_counter()
        jax.block_until_ready(fn())
        times.append(time.perf_counter() - t)
    return statistics.median(times), np.asarray(out)


def rel_rms(img: np.ndarray, ref: np.ndarray) -> float:
    lit = ref[..., 0] > 0
    return float(np.sqrt(np.mean((img[lit] - ref[lit]) ** 2) / np.mean(ref[lit] ** 2)))


def measure(error=rel_rms, progress: str = "render_tradeoff") -> tuple[list, dict]:
    """Every (mode, size, K) render timed beside ``exact``: ``(rows, exact_seconds)``, a
    row ``(mode, size, K, faces, seconds, seconds / exact's, error(img, exact_img))``."""
    rows = []
    jobs = [(s, k, m) for s in SIZES for k in TESSELLATIONS for m in MODES]
    exact_time, exact_img = {}, {}
    meshes = {k: bf.uv_sphere(k) for k in TESSELLATIONS}
    for s in SIZES:
        exact_time[s], exact_img[s] = timed(lambda s=s: bf.exact(MODEL, size=s), 20)
    for s, k, mode in tqdm(jobs, desc=progress, file=sys.stderr):
        shader = SHADERS[mode]
        repeats = 10 if s < 512 else 7
        t, img = timed(lambda: shader(MODEL, meshes[k], size=s), repeats)
        rows.append(
            (mode, s, k, meshes[k].n_faces, t, t / exact_time[s], error(img, exact_img[s]))
        )
    return rows, exact_time


def main() -> int:
    rows, exact_time = measure()
    lines = [
        "# render_tradeoff: shading modes, time after compilation vs error against exact",
        "",
        f"Machine: {platform.machine()}, os.cpu_count() = {os.cpu_count()}, "
        f"jax {jax.__version__} ({jax.default_backend()}), float32, "
        f"date {time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())}.",
        "",
        "Model: CookTorrance(kd=0.1, ks=0.9, m=0.1, eta=1.5) on a UV sphere with K rings",
        "(4K(K-1) faces) in the default scene. Time: median wall time of 10 renders (7 at 512)",
        "after one compiling call, `jax.block_until_ready` included. Baseline: the `exact`",
        "ray-cast mode at the same size (median of 20); ratio = time / exact time. Error:",
        "relative RMS against `exact` over the pixels `exact` lights (silhouette pixels",
        "that the polygonal outline misses count as errors too).",
        "The CPU was shared with other jobs while this ran; timings are indicative.",
        "",
        "| size | exact ms |",
        "|---:|---:|",
    ]
    lines += [f"| {s} | {1e3 * exact_time[s]:.1f} |" for s in SIZES]
    lines += [
        "",
        "| mode | size | K | faces | ms | x exact | rel. RMS error |",
        "|---|---:|---:|---:|---:|---:|---:|",
    ]
    for mode, s, k, f, t, ratio, err in rows:
        lines.append(f"| {mode} | {s} | {k} | {f} | {1e3 * t:.1f} | {ratio:.1f} | {err:.4f} |")
    phong512 = [r for r in rows if r[0] == "phong" and r[1] == 512]
    best = min(phong512, key=lambda r: r[4])
    lines += [
        "",
        "Target: a 512² Phong-shaded sphere under 100 ms after compilation on 2 cores. "
        + ", ".join(f"K={r[2]}: {1e3 * r[4]:.0f} ms" for r in phong512)
        + f" (fastest {1e3 * best[4]:.0f} ms).",
        "",
    ]
    os.makedirs(os.path.join(HERE, "results"), exist_ok=True)
    md = os.path.join(HERE, "results", "render_tradeoff.md")
    with open(md + ".tmp", "w") as fh:
        fh.write("\n".join(lines))
    os.replace(md + ".tmp", md)

    from matplotlib.figure import Figure

    fig = Figure(figsize=(7, 5))
    ax = fig.subplots()
    markers = {128: "o", 256: "s", 512: "^"}
    colours = {"flat": "tab:blue", "gouraud": "tab:orange", "phong": "tab:green"}
    for mode in MODES:
        for s in SIZES:
            pts = [(r[4] * 1e3, r[6]) for r in rows if r[0] == mode and r[1] == s]
            ax.plot(*zip(*pts), marker=markers[s], color=colours[mode], label=f"{mode} {s}²")
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel("time after compilation (ms)")
    ax.set_ylabel("relative RMS error vs exact")
    ax.set_title("shading modes: error vs time (K = 8, 16, 32, 64)")
    ax.legend(fontsize=7, ncol=3)
    png = os.path.join(HERE, "results", "render_tradeoff.png")
    fig.savefig(png + ".tmp.png", dpi=100)
    os.replace(png + ".tmp.png", png)
    print("\n".join(lines))
    print(f"wrote {md} and {png}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
