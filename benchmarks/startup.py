"""Time to the first result: the CLI in fresh processes, cold and warm, before against after.

Run: ``.venv/bin/python benchmarks/startup.py [--before REF] [--repeats N] [--quick]
[--python PY]``; writes ``benchmarks/results/startup.md``.

Commands, each in a fresh ``python`` process running ``brdffit.cli.main``:
``--version``; ``render FIT.json --size 256`` (EXR only, and with ``--png``);
``fit scan.csv`` as the demo fits it (Cook-Torrance, eta per channel, ks held at 1; the
option is ``--eta-per-channel`` or ``--per-channel eta``, whichever the variant has);
``demo``. The inputs (``scan.csv``, ``fit.json``) are each variant's own demo output.

- **Variants.** "before" is a temporary ``git worktree`` of ``--before`` (default: the
  commit this work started from), "after" one of ``--after`` (default ``HEAD``; ``.``
  is this work tree, uncommitted changes included). Both run
  with the same interpreter and packages; ``PYTHONPATH`` picks the source tree.
  Runs alternate between the variants so that a change of load hits both.
- **Interpreter.** ``--python`` (default: the one running this script) is the
  interpreter of every timed process, e.g. that of a venv holding only brdffit's
  runtime dependencies, as ``pip install brdffit`` makes it: the import of jax reads
  the metadata of every installed distribution, so the development venv, with the
  test, docs and bench extras, starts slower. Both trees are byte-compiled first and
  ``PYTHONDONTWRITEBYTECODE`` is cleared for the children, as in an installed package.
- **Cold / warm.** Cold: an empty ``BRDFFIT_CACHE_DIR`` for every run. Warm: a cache
  folder that one earlier run of every command has filled.
- **Wall, CPU.** Wall from just before the process starts until ``wait4`` returns;
  user + sys CPU from ``wait4``'s resource usage of that child. All runs are listed;
  the table gives the minimum and the median.
- **Breakdown** (one more run of each, instrumented, so slightly slower than the timed
  runs): the process runs under ``python -X importtime`` and registers listeners on
  JAX's monitoring events before calling the CLI. *interpreter*: the wall of
  ``python -c pass`` (minimum of the repeats). *imports*: the sum of the top-level
  cumulative times that ``-X importtime`` reports after the CLI starts, outside JAX's
  tracing, lowering and compiling (``colour`` and ``matplotlib`` are imported on first
  use, late in a run, and count here; what is imported inside those spans, such as
  ``scipy`` when an export's lowering initialises LAPACK, counts in the span and is
  given as *of which imports*). *stored programs*: the time in ``brdffit._aot._load``,
  which reads and deserialises the programs kept on disk (compiled executables; before
  49cc1af, traced programs whose compilation then hit the persistent cache).
  *tracing*: ``/jax/core/compile/jaxpr_trace_duration``; *lowering*:
  ``.../jaxpr_to_mlir_module_duration``; *cache load*: the
  ``backend_compile_duration`` of compilations that hit the persistent cache (key,
  read, deserialise); *compile*: that of those that missed. *other*: the rest of the
  in-process wall (execution, file IO, JAX's backend start, Python, LAPACK's
  initialisation for a stored program that calls it); negative where
  the spans overlap on two threads (the demo renders the truth beside the fit).
- **Load.** The machine is shared: ``os.getloadavg()`` is recorded before every run.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import re
import shutil
import statistics
import subprocess
import sys
import tempfile
import time

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)

#: The interpreter of the timed processes (``--python``; default: this one).
PYTHON = sys.executable

#: The commit this work started from: the "before" of the results.
DEFAULT_BEFORE = "9dd33ad"

#: JAX monitoring events, short names.
_EVENTS = {
    "/jax/core/compile/jaxpr_trace_duration": "trace",
    "/jax/core/compile/jaxpr_to_mlir_module_duration": "lower",
    "/jax/core/compile/backend_compile_duration": "backend",
    "/jax/compilation_cache/cache_retrieval_time_sec": "retrieve",
}

#: The events that time a span (trace, lower, compile): imports inside one count there.
_SPANS = tuple(list(_EVENTS)[:3])


# ---- the instrumented child (python -X importtime startup.py --probe OUT -- ARGS) ----
def _probe(out: str, argv: list[str]) -> int:
    """Run the CLI with JAX's monitoring listeners; write the events to ``out`` (JSON)."""
    print("startup-probe-begin", file=sys.stderr, flush=True)  # marks where imports count
    t0 = time.perf_counter()
    import jax.monitoring as mon

    events: list = []
    hits: list = []

    def on_duration(event, duration, **kw):
        if event in _EVENTS:
            events.append((_EVENTS[event], kw.get("fun_name", ""), duration))
            if event in _SPANS:
                print("startup-probe-close", file=sys.stderr, flush=True)

    def on_start(event, value, **kw):  # JAX records a span's start time as a scalar
        if event in _SPANS:
            print("startup-probe-open", file=sys.stderr, flush=True)

    def on_event(event, **kw):
        if event in ("/jax/compilation_cache/cache_hits", "/jax/compilation_cache/cache_misses"):
            hits.append(event.rsplit("/", 1)[1])

    mon.register_event_duration_secs_listener(on_duration)
    mon.register_event_listener(on_event)
    mon.register_scalar_listener(on_start)
    stored = [0.0]  # seconds in _aot._load: reading and deserialising stored programs
    try:
        from brdffit import _aot
    except ImportError:  # a variant from before the stored programs: nothing to time
        _aot = None
    if _aot is not None:
        load = _aot._load

        def timed_load(*a, **kw):
            t = time.perf_counter()
            try:
                return load(*a, **kw)
            finally:
                stored[0] += time.perf_counter() - t

        _aot._load = timed_load
    from brdffit.cli import main

    try:
        rc = main(argv)
    except SystemExit as done:  # --version exits through argparse
        rc = done.code or 0
    total = time.perf_counter() - t0
    with open(out, "w") as fh:
        json.dump(
            {"rc": rc, "total": total, "events": events, "hits": hits, "stored": stored[0]}, fh
        )
    return rc


_RASTER = """
import json, os, sys, time
import brdffit.cli as cli  # the variant's own flags (a constant before xla_flags())
os.environ.setdefault("XLA_FLAGS", cli.xla_flags() if hasattr(cli, "xla_flags") else cli.XLA_FLAGS)
import brdffit as bf
from brdffit.render import _raster
size = int(sys.argv[1])
mesh = bf.uv_sphere(32)
xy, z, w = bf.default_scene().camera.project(mesh.vertices, size)
t0 = time.process_time()
compiled = _raster.rasterize.lower(xy, z, w, mesh.faces, size).compile()
cpu = time.process_time() - t0
runs = []
for _ in range(20):
    t0 = time.perf_counter()
    compiled(xy, z, w, mesh.faces).face.block_until_ready()
    runs.append(time.perf_counter() - t0)
print(json.dumps({"compile": cpu, "run": min(runs)}))
"""


def _raster(variants: dict, repeats: int) -> dict:
    """Rasterizer compile CPU time and run time of each variant, fresh process per run."""
    out: dict = {}
    for rep in range(repeats):
        for size in (256, 512):
            for variant in list(variants) if rep % 2 == 0 else list(variants)[::-1]:
                cmd = [PYTHON, "-c", _RASTER, str(size)]
                env = _env(variants[variant], "off")
                res = subprocess.run(cmd, env=env, capture_output=True, text=True)
                if res.returncode == 0:
                    out.setdefault((variant, size), []).append(json.loads(res.stdout))
    return out


# ---- the parent ----------------------------------------------------------------------
def _env(tree: str, cache: str) -> dict:
    env = dict(os.environ)
    # an installed package has its bytecode (pip compiles it); so do the trees (main)
    env.pop("PYTHONDONTWRITEBYTECODE", None)
    env["PYTHONPATH"] = os.pathsep.join([os.path.join(tree, "src"), tree])
    env["BRDFFIT_CACHE_DIR"] = cache
    return env


_MAIN = "import sys; from brdffit.cli import main; sys.exit(main(sys.argv[1:]))"


def _timed(cmd: list[str], env: dict, log: str) -> dict:
    """Run ``cmd``; wall, user + sys CPU of the child, exit status, load before."""
    load = os.getloadavg()[0]
    with open(log, "wb") as fh:
        t0 = time.perf_counter()
        proc = subprocess.Popen(cmd, env=env, stdout=fh, stderr=subprocess.STDOUT)
        _, status, usage = os.wait4(proc.pid, 0)
        wall = time.perf_counter() - t0
    proc.returncode = os.waitstatus_to_exitcode(status)
    return {
        "wall": wall,
        "cpu": usage.ru_utime + usage.ru_stime,
        "rc": proc.returncode,
        "load": load,
    }


def _commands(work: str) -> dict[str, list[str]]:
    """Command name -> CLI arguments, with ``{W}`` standing for the variant's work folder."""
    del work
    return {
        "--version": ["--version"],
        "render 256²": ["render", "{W}/demo/fit.json", "--size", "256", "--out", "{W}/r.exr"],
        "render 256² + PNG": [
            "render",
            "{W}/demo/fit.json",
            "--size",
            "256",
            "--out",
            "{W}/r.exr",
            "--png",
            "{W}/r.png",
        ],
        "fit (demo table)": [
            "fit",
            "{W}/demo/scan.csv",
            "--model",
            "cook-torrance",
            "{PER_CHANNEL_ETA}",
            "--fixed",
            "ks=1,1,1",
            "--out",
            "{W}/f.json",
        ],
        "demo": ["demo", "--out-dir", "{W}/demo"],
    }


def _args(template: list[str], work: str) -> list[str]:
    """The arguments with ``{W}`` filled in and the variant's per-channel eta option."""
    with open(os.path.join(work, "per_channel.txt")) as fh:
        eta = fh.read().split()
    out = []
    for a in template:
        out += eta if a == "{PER_CHANNEL_ETA}" else [a.replace("{W}", work)]
    return out


def _per_channel_option(tree: str) -> str:
    """``--per-channel eta`` where the variant's ``fit`` has it, else ``--eta-per-channel``."""
    cmd = [PYTHON, "-c", _MAIN, "fit", "--help"]
    res = subprocess.run(cmd, env=_env(tree, "off"), capture_output=True, text=True)
    return "--per-channel eta" if "--per-channel" in res.stdout else "--eta-per-channel"


def _breakdown(tree, work, cache, args, log) -> dict:
    out = os.path.join(work, "probe.json")
    if os.path.exists(out):
        os.remove(out)
    cmd = [PYTHON, "-X", "importtime", os.path.abspath(__file__), "--probe", out, "--"]
    res = _timed(cmd + args, _env(tree, cache), log)
    if res["rc"] != 0 or not os.path.exists(out):
        with open(log, encoding="utf-8", errors="replace") as fh:
            tail = [ln for ln in fh.read().splitlines() if not ln.startswith("import time")]
        print("  probe failed:\n" + "\n".join(tail[-15:]), file=sys.stderr)
    if not os.path.exists(out):
        return {"rc": res["rc"]}
    with open(out) as fh:
        probe = json.load(fh)
    with open(log, encoding="utf-8", errors="replace") as fh:
        text = fh.read()
    after = text.split("startup-probe-begin", 1)[-1]
    imports, inside, by_pkg, depth = 0.0, 0.0, {}, 0
    for line in after.splitlines():
        if line.startswith("startup-probe-"):
            depth += 1 if line.endswith("open") else -1
            continue
        m = re.match(r"import time:\s+(\d+) \|\s+(\d+) \|( *)(\S+)", line)
        if not m:
            continue
        self_us, cum_us, indent, name = int(m[1]), int(m[2]), len(m[3]), m[4]
        if indent == 1:  # a top-level import: its cumulative time counts once
            if depth > 0:  # imported while tracing, lowering or compiling: counted there
                inside += cum_us / 1e6
            else:
                imports += cum_us / 1e6
        top = name.split(".")[0]
        by_pkg[top] = by_pkg.get(top, 0.0) + self_us / 1e6
    sums = {"trace": 0.0, "lower": 0.0, "hit": 0.0, "miss": 0.0, "retrieve": 0.0}
    backends = [e for e in probe["events"] if e[0] == "backend"]
    for kind, _, d in probe["events"]:
        if kind in ("trace", "lower", "retrieve"):
            sums[kind] += d
    # backend_compile events and hit/miss events come in the same order, one each.
    for (_, _, d), h in zip(backends, probe["hits"], strict=False):
        sums["hit" if h == "cache_hits" else "miss"] += d
    for _, _, d in backends[len(probe["hits"]) :]:  # compilations that skip the cache
        sums["miss"] += d
    stored = probe.get("stored", 0.0)
    counted = imports + sums["trace"] + sums["lower"] + sums["hit"] + sums["miss"] + stored
    return {
        "rc": probe["rc"],
        "wall": res["wall"],
        "in_process": probe["total"],
        "imports": imports,
        "imports_inside": inside,
        **sums,
        "stored": stored,
        "n_hit": probe["hits"].count("cache_hits"),
        "n_miss": probe["hits"].count("cache_misses"),
        "other": probe["total"] - counted,
        "by_pkg": by_pkg,
    }


def _fmt(x, digits=2):
    return "–" if x is None else f"{x:.{digits}f}"


def _git(*args) -> str:
    return subprocess.run(
        ["git", "-C", ROOT, *args], capture_output=True, text=True, check=True
    ).stdout.strip()


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--before", default=DEFAULT_BEFORE, help="git ref of the 'before' code")
    ap.add_argument(
        "--after", default="HEAD", help="git ref of the 'after' code, or '.' for this work tree"
    )
    ap.add_argument("--repeats", type=int, default=5, help="warm runs per command (default 5)")
    ap.add_argument("--cold-repeats", type=int, default=2, help="cold runs per command")
    ap.add_argument("--quick", action="store_true", help="2 warm, 1 cold run per command")
    ap.add_argument("--only", default=None, help="comma-separated command names to run")
    ap.add_argument("--out", default=os.path.join(HERE, "results", "startup.md"))
    ap.add_argument(
        "--python",
        default=sys.executable,
        help="interpreter of the timed processes, e.g. of a venv with only brdffit's "
        "runtime dependencies (default: this one)",
    )
    opts = ap.parse_args()
    global PYTHON
    PYTHON = opts.python
    if opts.quick:
        opts.repeats, opts.cold_repeats = 2, 1

    scratch = tempfile.mkdtemp(prefix="brdffit-startup-")
    trees = {"before": os.path.join(scratch, "before"), "after": os.path.join(scratch, "after")}
    if opts.after == ".":
        trees["after"] = ROOT
    try:
        for variant, tree in trees.items():
            if tree != ROOT:
                _git("worktree", "add", "--detach", tree, getattr(opts, variant))
            dirs = [os.path.join(tree, d) for d in ("src", "data_synth")]
            subprocess.run([PYTHON, "-m", "compileall", "-q", *dirs], env=_env(tree, "off"))
        _measure(opts, scratch, trees)
    finally:
        for tree in trees.values():
            if tree != ROOT and os.path.exists(tree):
                subprocess.run(["git", "-C", ROOT, "worktree", "remove", "--force", tree])
        shutil.rmtree(scratch, ignore_errors=True)


def _measure(opts, scratch: str, trees: dict) -> None:
    """The timed and the instrumented runs; writes the results file."""
    variants = dict(trees)
    works = {v: os.path.join(scratch, f"work-{v}") for v in variants}
    for variant, w in works.items():
        os.makedirs(w)
        with open(os.path.join(w, "per_channel.txt"), "w") as fh:
            fh.write(_per_channel_option(variants[variant]))
    warm_caches = {v: os.path.join(scratch, f"cache-warm-{v}") for v in variants}
    commands = _commands(scratch)
    if opts.only:
        keep = {c.strip() for c in opts.only.split(",")}
        commands = {k: v for k, v in commands.items() if k in keep or k == "demo"}
    order = ["demo"] + [c for c in commands if c != "demo"]  # demo first: it makes the inputs
    loads = [os.getloadavg()]
    runs: dict = {}
    n_cold = 0

    def run(variant, name, state):
        nonlocal n_cold
        tree, work = variants[variant], works[variant]
        if state == "cold":
            n_cold += 1
            cache = os.path.join(scratch, f"cache-cold-{n_cold}")
        else:
            cache = warm_caches[variant]
        log = os.path.join(scratch, f"{variant}-{len(runs)}.log")
        cmd = [PYTHON, "-c", _MAIN, *_args(commands[name], work)]
        res = _timed(cmd, _env(tree, cache), log)
        runs.setdefault((variant, name, state), []).append(res)
        if state == "cold":
            shutil.rmtree(cache, ignore_errors=True)
        if res["rc"] != 0:
            with open(log, encoding="utf-8", errors="replace") as fh:
                tail = fh.read()[-600:]
            print(f"  {variant} {name} {state}: exit {res['rc']}\n{tail}", file=sys.stderr)
        print(
            f"{variant:6s} {state:4s} {name:18s} wall {res['wall']:6.2f} s  "
            f"cpu {res['cpu']:6.2f} s  load {res['load']:.2f}",
            file=sys.stderr,
        )

    interp = []
    for _ in range(max(3, opts.repeats)):
        interp.append(_timed([PYTHON, "-c", "pass"], _env(ROOT, "off"), os.devnull)["wall"])
    for state, reps in (("cold", opts.cold_repeats), ("warm", opts.repeats)):
        if state == "warm":  # fill each variant's warm cache with one run of everything
            for name in order:
                for variant in variants:
                    tree, work = variants[variant], works[variant]
                    cmd = [PYTHON, "-c", _MAIN, *_args(commands[name], work)]
                    _timed(cmd, _env(tree, warm_caches[variant]), os.devnull)
        for name in order:
            for rep in range(reps):
                pair = list(variants) if rep % 2 == 0 else list(variants)[::-1]
                for variant in pair:
                    run(variant, name, state)
    loads.append(os.getloadavg())
    breakdown = {}
    for state in ("cold", "warm"):
        for name in order:
            for variant in variants:
                cache = warm_caches[variant]
                if state == "cold":
                    cache = os.path.join(scratch, "cache-probe-cold")
                    shutil.rmtree(cache, ignore_errors=True)
                log = os.path.join(scratch, f"probe-{variant}-{state}.log")
                args = _args(commands[name], works[variant])
                breakdown[(variant, name, state)] = _breakdown(
                    variants[variant], works[variant], cache, args, log
                )
    raster = _raster(variants, 2 if opts.quick else 3)
    loads.append(os.getloadavg())
    after_ref = _git("rev-parse", "--short", "HEAD" if opts.after == "." else opts.after)
    dirty = opts.after == "." and bool(_git("status", "--porcelain", "--", "src", "data_synth"))
    before_ref = _git("rev-parse", "--short", opts.before)

    _write(opts, runs, breakdown, interp, loads, order, before_ref, after_ref, dirty, raster)


_VERSIONS = """
import importlib.metadata as m, platform
names = ("jax", "jaxlib", "numpy", "ml_dtypes", "equinox", "colour-science", "matplotlib")
print(f"Python {platform.python_version()}; " + ", ".join(f"{n} {m.version(n)}" for n in names)
      + f"; {len(list(m.distributions()))} installed distributions")
"""


def _interpreter() -> str:
    """This venv's interpreter, or the other one's folder name (no paths of this machine)."""
    if os.path.abspath(os.path.dirname(os.path.dirname(PYTHON))) == os.path.abspath(sys.prefix):
        return "`.venv` (the development environment: `make test`'s extras included)"
    venv = os.path.basename(os.path.dirname(os.path.dirname(PYTHON)))
    return f"`{venv}` (`--python`: a venv of `pip install .`, brdffit's runtime dependencies)"


def _versions() -> str:
    """The timed interpreter's versions, and how many distributions it has installed
    (jax's import reads the metadata of every one, looking for a ROCm plugin)."""
    res = subprocess.run([PYTHON, "-c", _VERSIONS], capture_output=True, text=True, check=True)
    return res.stdout.strip()


def _write(opts, runs, breakdown, interp, loads, order, before_ref, after_ref, dirty, raster):
    lines = [
        "# Time to the first result: the CLI in fresh processes",
        "",
        f"Machine: `os.cpu_count()` = {os.cpu_count()}, {platform.machine()}; "
        f"interpreter {_interpreter()}: {_versions()}. The machine is shared with other "
        "jobs: `os.getloadavg()` (1, 5, 15 min) was "
        + " -> ".join("(" + ", ".join(f"{x:.2f}" for x in la) + ")" for la in loads)
        + " at the start, after the timed runs and at the end; the 1-min load before each "
        "run is listed with it.",
        "",
        f"before = `{before_ref}`, after = `{after_ref}`"
        + (" plus uncommitted changes in src/" if dirty else "")
        + f". {opts.repeats} warm and {opts.cold_repeats} cold runs per command and variant, "
        f"alternating. Interpreter start (`python -c pass`): min {min(interp):.3f} s.",
        "",
        __doc__.split("\n", 2)[2].strip(),
        "",
        "## Wall and CPU time (seconds)",
        "",
        "| command | state | before wall min / med | after wall min / med | after / before "
        "(min) | before cpu min | after cpu min | all after walls (load) |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for name in order:
        for state in ("warm", "cold"):
            b, a = runs.get(("before", name, state), []), runs.get(("after", name, state), [])
            if not a and not b:
                continue
            ok_b = [r for r in b if r["rc"] == 0]
            ok_a = [r for r in a if r["rc"] == 0]

            def mm(rs, k):
                if not rs:
                    return "failed"
                vals = [r[k] for r in rs]
                return f"{min(vals):.2f} / {statistics.median(vals):.2f}"

            ratio = (
                f"{min(r['wall'] for r in ok_a) / min(r['wall'] for r in ok_b):.2f}"
                if ok_a and ok_b
                else "–"
            )
            cpu_b = _fmt(min(r["cpu"] for r in ok_b)) if ok_b else "failed"
            cpu_a = _fmt(min(r["cpu"] for r in ok_a)) if ok_a else "failed"
            every = ", ".join(
                f"{r['wall']:.2f}"
                + ("" if r["rc"] == 0 else f" (exit {r['rc']})")
                + f" ({r['load']:.1f})"
                for r in a
            )
            lines.append(
                f"| {name} | {state} | {mm(b, 'wall')} | {mm(a, 'wall')} | {ratio} | "
                f"{cpu_b} | {cpu_a} | {every} |"
            )
    lines += [
        "",
        "All before walls (load): "
        + "; ".join(
            f"{name} {state}: "
            + ", ".join(f"{r['wall']:.2f} ({r['load']:.1f})" for r in runs[("before", name, state)])
            for name in order
            for state in ("warm", "cold")
            if ("before", name, state) in runs
        )
        + ".",
        "",
        "## Where the time goes (one instrumented run each, seconds)",
        "",
        "| command | state | variant | wall | imports | tracing | lowering | cache load (hits) "
        "| compile (misses) | of which imports | stored programs | other | hits / misses |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for name in order:
        for state in ("warm", "cold"):
            for variant in ("before", "after"):
                r = breakdown.get((variant, name, state))
                if r is None:
                    continue
                if "imports" not in r:
                    lines.append(
                        f"| {name} | {state} | {variant} | failed (exit {r['rc']}) ||||||||"
                    )
                    continue
                lines.append(
                    f"| {name} | {state} | {variant} | {r['wall']:.2f} | {r['imports']:.2f} | "
                    f"{r['trace']:.2f} | {r['lower']:.2f} | {r['hit']:.2f} | {r['miss']:.2f} | "
                    f"{r['imports_inside']:.2f} | {r['stored']:.2f} | {r['other']:.2f} | "
                    f"{r['n_hit']} / {r['n_miss']} |"
                )
    lines += [
        "",
        "## Import cost by package (self time summed per top-level package, seconds)",
        "",
    ]
    for name in [n for n in ("render 256² + PNG", "fit (demo table)") if n in order]:
        cols = []
        for variant in ("before", "after"):
            r = breakdown.get((variant, name, "warm"), {})
            cols.append(r.get("by_pkg", {}))
        pkgs = sorted(set(cols[0]) | set(cols[1]), key=lambda p: -max(c.get(p, 0) for c in cols))
        lines += [
            f"`{name}`, warm:",
            "",
            "| package | before | after |",
            "|---|---|---|",
        ]
        for p in pkgs[:14]:
            lines.append(f"| {p} | {cols[0].get(p, 0):.3f} | {cols[1].get(p, 0):.3f} |")
        lines.append("")
    lines += [
        "## The rasterizer alone: compile against run time",
        "",
        "`rasterize` of a 32-ring UV sphere (3968 faces), default camera, in a fresh "
        "process per run (no persistent cache): XLA compile CPU time (`time.process_time`, "
        "all threads) and the run's wall (min of 20). Before: passes in levels over ever "
        "fewer tiles, one loop body per level (4 at 256², 5 at 512²); after: one loop, a "
        "batch of the busiest unfinished tiles per step. Fragments are identical.",
        "",
        "| size | variant | compile CPU s (runs) | run ms (runs) |",
        "|---|---|---|---|",
    ]
    for (variant, size), rs in sorted(raster.items(), key=lambda kv: (kv[0][1], kv[0][0])):
        comp = ", ".join(f"{r['compile']:.2f}" for r in rs)
        run = ", ".join(f"{r['run'] * 1e3:.1f}" for r in rs)
        lines.append(f"| {size} | {variant} | {comp} | {run} |")
    with open(opts.out, "w") as fh:
        fh.write("\n".join(lines) + "\n")
    print(f"wrote {opts.out}", file=sys.stderr)


if __name__ == "__main__":
    if len(sys.argv) > 2 and sys.argv[1] == "--probe":
        rest = sys.argv[3:]
        sys.exit(_probe(sys.argv[2], rest[1:] if rest[:1] == ["--"] else rest))
    main()
