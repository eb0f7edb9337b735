"""Slider-to-redraw latency of ``brdffit.explore``: a 128² sphere, a slice and a polar lobe.

Run: ``.venv/bin/python benchmarks/explore_latency.py [--moves N] [--size S]``; writes
``benchmarks/results/explore_latency.md``.

The explorer is built for Cook-Torrance with data (2,592 synthetic samples, so the
slice carries measured points and the RMSE is computed), its ipywidgets box is built,
and the slider callback itself is called, as a drag in Jupyter would call it: the
frame (slice, sphere and RMSE in one compiled call), the redraw on the Agg canvas, the
PNG sent to the image widget and the RMSE line. The first move is timed apart (it
includes compilation); then ``N`` moves of the roughness ``m`` in small steps (a drag)
and ``N`` moves of ``kd[g]``. A ``theta_i`` move redraws the views from scratch and is
timed apart. Breakdown: the compiled call alone, timed on the same moves.

JAX in its default configuration (float32, as in a notebook); the machine's load
average is recorded, since the machine is shared.
"""

from __future__ import annotations

import argparse
import os
import platform
import statistics
import sys
import time

HERE = os.path.dirname(os.path.abspath(__file__))
RESULTS = os.path.join(HERE, "results", "explore_latency.md")


def _ms(seconds: list[float]) -> str:
    q = sorted(seconds)
    p90 = q[min(len(q) - 1, int(round(0.9 * (len(q) - 1))))]
    return (
        f"{1e3 * statistics.median(q):.1f} | {1e3 * p90:.1f} | {1e3 * q[0]:.1f} | {1e3 * q[-1]:.1f}"
    )


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--moves", type=int, default=60, help="moves per slider (default 60)")
    parser.add_argument("--size", type=int, default=128, help="sphere side (default 128)")
    parser.add_argument("--out", default=RESULTS, help="results file")
    args = parser.parse_args(argv)

    import jax
    import numpy as np

    import brdffit as bf
    import data_synth

    load_before = os.getloadavg()
    truth = bf.CookTorrance(kd=[0.1, 0.2, 0.3], ks=[0.8, 0.6, 0.4], m=0.2, eta=1.5)
    samples = data_synth.synthesize(truth, data_synth.hemisphere(), noise=0.02, seed=0)
    t0 = time.perf_counter()
    ex = bf.explore(bf.CookTorrance(kd=0.2, ks=0.6, m=0.3, eta=1.5), samples, size=args.size)
    ex.widget  # noqa: B018  (the sliders, the image widget and the RMSE line)
    build = time.perf_counter() - t0
    m_move = ex._on_slider("m")
    kd_move = ex._on_slider("kd[g]")

    t0 = time.perf_counter()
    m_move({"new": 0.29})
    first = time.perf_counter() - t0

    def timed(callback, values):
        out = []
        for v in values:
            t = time.perf_counter()
            callback({"new": float(v)})
            out.append(time.perf_counter() - t)
        return out

    n = args.moves
    full_before = ex.full_draws
    m_times = timed(m_move, np.geomspace(0.28, 0.08, n))  # a drag toward a sharper lobe
    kd_times = timed(kd_move, np.linspace(0.2, 0.5, n))
    full = ex.full_draws - full_before
    theta_times = timed(ex._on_slider("theta_i"), [40.0, 50.0, 60.0, 45.0, 35.0])

    compute = []
    for v in np.geomspace(0.28, 0.08, n):
        ex._values["m"] = np.asarray(v)
        t = time.perf_counter()
        ex.compute()
        compute.append(time.perf_counter() - t)
    load_after = os.getloadavg()

    lines = [
        "# Explorer latency: slider to redraw",
        "",
        "`benchmarks/explore_latency.py` (run: `.venv/bin/python benchmarks/explore_latency.py`).",
        f"`brdffit.explore(CookTorrance, samples, size={args.size})` with its ipywidgets box; "
        "the slider's callback called directly (frame, redraw, PNG to the image widget, RMSE "
        "line). Views: the in-plane slice at θi = 30° (3 channels, log axis, 2,592 samples' "
        f"in-plane points), the polar lobe, the exact {args.size}² sphere. Target: under "
        "100 ms after the first draw on 2 cores.",
        "",
        f"- machine: `os.cpu_count()` = {os.cpu_count()}, {platform.machine()}, "
        f"CPython {platform.python_version()}, shared with other jobs",
        f"- jax {jax.__version__} ({jax.default_backend()}), default dtype "
        f"{np.dtype(jax.numpy.result_type(float)).name}",
        f"- load average (1, 5, 15 min) before: {', '.join(f'{x:.2f}' for x in load_before)}; "
        f"after: {', '.join(f'{x:.2f}' for x in load_after)}",
        "",
        f"Explorer built (first compile and draw, widgets): {build:.2f} s; the first move "
        f"after it: {1e3 * first:.0f} ms.",
        "",
        "| move | count | median [ms] | p90 [ms] | min [ms] | max [ms] |",
        "|---|---:|---:|---:|---:|---:|",
        f"| `m` (drag, 0.28 → 0.08) | {n} | {_ms(m_times)} |",
        f"| `kd[g]` (0.2 → 0.5) | {n} | {_ms(kd_times)} |",
        f"| `theta_i` (views redrawn from scratch) | 5 | {_ms(theta_times)} |",
        f"| the compiled frame alone (`m` moves) | {n} | {_ms(compute)} |",
        "",
        f"Of the {2 * n} parameter moves, {full} redrew every axis (the values left the "
        "drawn limits); the others redrew only the lines, the sphere and the RMSE line over "
        "the stored background (blitting). One compiled call per move: the model is rebuilt "
        "inside it with `replace`, so no move traces or compiles again "
        "(tests/test_explore.py checks that).",
        "",
    ]
    text = "\n".join(lines)
    with open(args.out, "w") as fh:
        fh.write(text)
    sys.stdout.write(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
