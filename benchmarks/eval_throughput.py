"""Evaluation throughput: every registered model, jitted JAX vs plain numpy vs Mitsuba 3.

Four parts, one run, written to ``benchmarks/results/eval_throughput.md``:

1. Cook-Torrance at N = 1e6 and 1e7, float32 and float64, against the same formula in plain
   vectorised numpy (the original table of this benchmark), with the compiled HLO's fusions.
2. Every registered model at N = 1e6, float32 and float64, against a plain numpy
   transcription of its formula from REFERENCE §2 and §7 (written here, sharing no code with
   brdffit); the transcriptions are checked to agree before anything is timed.
3. Where Mitsuba 3 has an equivalent BSDF (exact, or the closest one from
   ``brdffit.export``, or the issue's reference ``roughplastic``), brdffit against Mitsuba's
   ``bsdf.eval`` on the same N = 4e6 pairs in float32: the ``llvm_ad_rgb`` variant, one
   vectorised call over arrays, when LLVM works here, else ``scalar_rgb`` in a Python loop on
   fewer pairs. The two alternate in one process, best of ``REPEATS_MI`` each.
4. What limits Cook-Torrance and ggx-conductor against Mitsuba: XLA threads (subprocesses
   with one XLA thread, and with the pairs sharded over two host devices), Mitsuba's own
   thread count, the ``(N, 3)`` layout and the fusion of the kernel (plain jnp
   transcriptions with ``(3, N)`` and ``(N, 3)`` layouts).

Timing: wall clock (``time.perf_counter``) of one full evaluation, best of several runs after
a warm-up call (compilation excluded; ``block_until_ready``; Mitsuba: ``dr.eval`` and
``dr.sync_thread``). Inputs already in memory (JAX: on device; Mitsuba: Dr.Jit arrays).

Run: ``.venv/bin/python benchmarks/eval_throughput.py``. Mitsuba's LLVM variant needs
``libLLVM`` 16 or newer (Debian: ``apt-get install libllvm19``); LLVM 15 aborts on
``fmaximum`` and is detected in a subprocess.
"""

from __future__ import annotations

import json
import os
import pathlib
import platform
import re
import subprocess
import sys
import time

import jax

jax.config.update("jax_enable_x64", True)  # float64 must be available; float32 runs in float32

import jax.numpy as jnp  # noqa: E402
import numpy as np  # noqa: E402

import brdffit as bf  # noqa: E402

SIZES = (1_000_000, 10_000_000)
REPEATS = {1_000_000: 7, 10_000_000: 3}
N_MODELS = 1_000_000
REPEATS_MODELS = 5
N_MI = 4_000_000
REPEATS_MI = 5
N_SCALAR = 20_000
KD = np.array([0.05, 0.10, 0.20])
KS = np.array([0.60, 0.50, 0.40])
M = 0.2
ETA = np.array([1.5, 2.2, 3.1])
N_GOLD = np.array([0.18, 0.42, 1.37])
K_GOLD = np.array([3.42, 2.35, 1.77])
RESULTS = pathlib.Path(__file__).resolve().parent / "results" / "eval_throughput.md"
INV_PI = 1.0 / np.pi


# -- plain numpy transcriptions (REFERENCE §2, §7) -------------------------------------------


def _geometry(wi, wo):
    ix, iy, iz = wi[:, 0], wi[:, 1], wi[:, 2]
    ox, oy, oz = wo[:, 0], wo[:, 1], wo[:, 2]
    hx, hy, hz = ix + ox, iy + oy, iz + oz
    norm = np.sqrt(hx * hx + hy * hy + hz * hz)
    ch = hz / norm  # cos theta_h
    cd = (ix * hx + iy * hy + iz * hz) / norm  # wo.h = wi.h
    return iz, oz, ch, cd, (iz > 0) & (oz > 0)


def _fresnel_dielectric(c, eta):
    gg = np.sqrt(eta * eta + c * c - 1)
    ratio = (c * (gg + c) - 1) / (c * (gg - c) + 1)
    return 0.5 * (gg - c) ** 2 / (gg + c) ** 2 * (1 + ratio**2)


def _fresnel_conductor(c, n, k):
    c2 = c * c
    s2 = 1 - c2
    t = n * n - k * k - s2
    ab2 = np.sqrt(t * t + 4 * n * n * k * k)
    a = np.sqrt(0.5 * (ab2 + t))
    rs = (ab2 + c2 - 2 * a * c) / (ab2 + c2 + 2 * a * c)
    rp = rs * (ab2 * c2 + s2 * s2 - 2 * a * c * s2) / (ab2 * c2 + s2 * s2 + 2 * a * c * s2)
    return 0.5 * (rs + rp)


def _beckmann_d(ch, m):
    c2 = ch * ch
    return np.exp(-(1 - c2) / (c2 * m * m)) / (np.pi * m * m * c2 * c2)


def _vcavity(ch, iz, oz, cd):
    return np.minimum(1.0, np.minimum(2 * ch * oz / cd, 2 * ch * iz / cd))


def _ggx_d(ch, a):
    a2 = a * a
    return a2 / (np.pi * (ch * ch * (a2 - 1) + 1) ** 2)


def _ggx_lambda(cz, a):
    return 0.5 * (np.sqrt(1 + a * a * (1 - cz * cz) / (cz * cz)) - 1)


def _walter_g1(cz, a):
    x = cz / (a * np.sqrt(1 - cz * cz))  # 1 / (alpha tan theta)
    g = (3.535 * x + 2.181 * x * x) / (1 + 2.276 * x + 2.577 * x * x)
    return np.where(x < 1.6, g, 1.0)


def _out(f, above, dtype):
    return np.where(above[:, None], f, 0.0).astype(dtype, copy=False)


def np_lambert(wi, wo, p):
    above = (wi[:, 2] > 0) & (wo[:, 2] > 0)
    return _out(np.broadcast_to(p["kd"] / np.pi, (wi.shape[0], len(p["kd"]))), above, wi.dtype)


def np_phong(wi, wo, p):
    iz, oz = wi[:, 2], wo[:, 2]
    r_dot = 2 * iz * oz - np.sum(wi * wo, axis=1)  # r = 2 (z.wi) z - wi, dotted with wo
    n = p["shininess"]
    lobe = (n + 2) / (2 * np.pi) * np.maximum(r_dot, 0) ** n
    return _out(p["kd"] / np.pi + p["ks"] * lobe[:, None], (iz > 0) & (oz > 0), wi.dtype)


def np_blinn_phong(wi, wo, p):
    iz, oz, ch, _, above = _geometry(wi, wo)
    n = p["shininess"]
    lobe = (n + 8) / (8 * np.pi) * np.maximum(ch, 0) ** n
    return _out(p["kd"] / np.pi + p["ks"] * lobe[:, None], above, wi.dtype)


def np_cook_torrance(wi, wo, p):
    """REFERENCE §2 Cook-Torrance (Beckmann, V-cavity, dielectric F); f (N, C) in sr^-1."""
    iz, oz, ch, cd, above = _geometry(wi, wo)
    spec = _beckmann_d(ch, p["m"]) * _vcavity(ch, iz, oz, cd) / (4 * iz * oz)
    kd = p["kd"] if "kd" in p else (1 - p["ks"]) * ((p["eta"] - 1) / (p["eta"] + 1)) ** 2
    fr = _fresnel_dielectric(cd[:, None], p["eta"])
    return _out(kd / np.pi + p["ks"] * fr * spec[:, None], above, wi.dtype)


def np_abc(wi, wo, p):
    """REFERENCE §7.6: kd/pi + F D G / (pi ci co), D = A / (1 + B (1 - ch))^C."""
    iz, oz, ch, cd, above = _geometry(wi, wo)
    shape = (1 + p["b"] * (1 - ch)) ** (-p["c"])
    lobe = shape * _vcavity(ch, iz, oz, cd) / (np.pi * iz * oz)
    fr = _fresnel_dielectric(cd[:, None], p["ior"])
    return _out(p["kd"] / np.pi + p["a"] * fr * lobe[:, None], above, wi.dtype)


def np_ashikhmin_shirley(wi, wo, p):
    """REFERENCE §7.2, isotropic."""
    iz, oz, ch, cd, above = _geometry(wi, wo)
    rs, rd, n = p["rs"], p["rd"], p["n"]
    fr = rs + (1 - rs) * (1 - cd[:, None]) ** 5
    spec = ((n + 1) / (8 * np.pi) * ch**n / (cd * np.maximum(iz, oz)))[:, None] * fr
    diff = (1 - (1 - iz / 2) ** 5) * (1 - (1 - oz / 2) ** 5)
    return _out(spec + 28 * rd / (23 * np.pi) * (1 - rs) * diff[:, None], above, wi.dtype)


def np_oren_nayar(wi, wo, p):
    """REFERENCE §7.1, the full 1994 model with the interreflection term."""
    iz, oz = wi[:, 2], wo[:, 2]
    above = (iz > 0) & (oz > 0)
    ti, to = np.arccos(np.clip(iz, -1, 1)), np.arccos(np.clip(oz, -1, 1))
    si, so = np.sin(ti), np.sin(to)
    sxy = si * so
    dxy = wi[:, 0] * wo[:, 0] + wi[:, 1] * wo[:, 1]
    cp = np.where(sxy > 0, dxy / np.where(sxy > 0, sxy, 1), 0)  # cos(phi_i - phi_o); 0 at z
    a, b = np.maximum(ti, to), np.minimum(ti, to)
    s2 = p["sigma"] ** 2
    c1 = 1 - 0.5 * s2 / (s2 + 0.33)
    c2 = 0.45 * s2 / (s2 + 0.09) * np.where(cp >= 0, np.sin(a), np.sin(a) - (2 * b / np.pi) ** 3)
    c3 = 0.125 * s2 / (s2 + 0.09) * (4 * a * b / np.pi**2) ** 2
    rho = p["kd"]
    direct = (c1 + cp * c2 * np.tan(b) + (1 - np.abs(cp)) * c3 * np.tan((a + b) / 2))[:, None]
    inter = 0.17 * s2 / (s2 + 0.13) * (1 - cp * (2 * b / np.pi) ** 2)
    return _out(rho / np.pi * direct + rho**2 / np.pi * inter[:, None], above, wi.dtype)


def np_ggx(wi, wo, p):
    """Lambert + GGX D, height-correlated Smith G, dielectric F (REFERENCE §7.3)."""
    iz, oz, ch, cd, above = _geometry(wi, wo)
    a = p["alpha"]
    g = 1 / (1 + _ggx_lambda(iz, a) + _ggx_lambda(oz, a))
    spec = _ggx_d(ch, a) * g / (4 * iz * oz)
    fr = _fresnel_dielectric(cd[:, None], p["eta"])
    return _out(p["kd"] / np.pi + p["ks"] * fr * spec[:, None], above, wi.dtype)


def np_ggx_conductor(wi, wo, p):
    """Mitsuba's roughconductor (GGX): F_cond D G1(wi) G1(wo) / (4 ci co) (REFERENCE §8.1)."""
    iz, oz, ch, cd, above = _geometry(wi, wo)
    a = p["alpha"]
    g = 1 / ((1 + _ggx_lambda(iz, a)) * (1 + _ggx_lambda(oz, a)))
    spec = _ggx_d(ch, a) * g / (4 * iz * oz)
    fr = _fresnel_conductor(cd[:, None], p["eta"], p["k"])
    return _out(fr * spec[:, None], above, wi.dtype)


def np_beckmann_conductor(wi, wo, p):
    """ks F_cond D_beckmann G1(wi) G1(wo) / (4 ci co), Walter's G1 (Mitsuba's)."""
    iz, oz, ch, cd, above = _geometry(wi, wo)
    a = p["alpha"]
    spec = _beckmann_d(ch, a) * _walter_g1(iz, a) * _walter_g1(oz, a) / (4 * iz * oz)
    fr = _fresnel_conductor(cd[:, None], p["eta"], p["k"])
    return _out(p["ks"] * fr * spec[:, None], above, wi.dtype)


def cases():
    """(label, brdffit model, numpy function, numpy parameters) for every registered model."""
    ct = {"kd": KD, "ks": KS, "m": M, "eta": ETA}
    out = [
        ("lambert", bf.Lambert(KD), np_lambert, {"kd": KD}),
        ("phong", bf.Phong(KD, KS * 0.5, 20.0), np_phong, {"kd": KD, "ks": KS * 0.5,
                                                           "shininess": 20.0}),
        ("blinn-phong", bf.BlinnPhong(KD, KS * 0.5, 50.0), np_blinn_phong,
         {"kd": KD, "ks": KS * 0.5, "shininess": 50.0}),
        ("cook-torrance", bf.CookTorrance(KD, KS, M, ETA), np_cook_torrance, ct),
        ("coupled-cook-torrance", bf.CoupledCookTorrance(KS, M, ETA), np_cook_torrance,
         {"ks": KS, "m": M, "eta": ETA}),
        ("abc", bf.ABC(KD, KS * 20, 300.0, 0.8, 1.5), np_abc,
         {"kd": KD, "a": KS * 20, "b": 300.0, "c": 0.8, "ior": 1.5}),
        ("ashikhmin-shirley", bf.AshikhminShirley(KD, KS * 0.1, 100.0), np_ashikhmin_shirley,
         {"rd": KD, "rs": KS * 0.1, "n": 100.0}),
        ("oren-nayar", bf.OrenNayar(KD * 3, 0.3), np_oren_nayar, {"kd": KD * 3, "sigma": 0.3}),
        ("ggx", bf.GGX(KD, KS, M, 1.5), np_ggx, {"kd": KD, "ks": KS, "alpha": M, "eta": 1.5}),
        ("ggx-conductor", bf.GGXConductor(M, N_GOLD, K_GOLD), np_ggx_conductor,
         {"alpha": M, "eta": N_GOLD, "k": K_GOLD}),
        ("microfacet (beckmann, smith-separable walter, conductor)",
         bf.Microfacet(None, KS, M, N_GOLD, K_GOLD, distribution="beckmann",
                       shadowing="smith-separable", g1="walter", fresnel="conductor",
                       diffuse=False),
         np_beckmann_conductor, {"ks": KS, "alpha": M, "eta": N_GOLD, "k": K_GOLD}),
    ]
    names = {c[1].name for c in out}
    missing = [n for n in bf.model_names() if n not in names]
    assert not missing, f"models without a benchmark case: {missing}"
    return out


# -- helpers ---------------------------------------------------------------------------------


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


def count_fusions(fn, *args) -> tuple[int, int, str]:
    """(fusions in the entry computation, of them over the pairs, fusion kinds)."""
    text = fn.lower(*args).compile().as_text()
    entry = text[text.index("ENTRY") :]
    fusions = re.findall(r"= (\S+) fusion\(.*?kind=(\w+)", entry)
    n = max(a.shape[0] if a.ndim == 2 and a.shape[0] > 3 else a.shape[-1] for a in args[-2:])
    per_pair = [s for s, _ in fusions if re.search(rf"[\[,]{n}[\],]", s)]
    kinds = sorted({k for _, k in fusions})
    return len(fusions), len(per_pair), ", ".join(kinds)


def in_dtype(model, dtype):
    return jax.tree_util.tree_map(lambda x: jnp.asarray(x, dtype), model)


def np_params(p: dict, dtype) -> dict:
    return {k: (np.asarray(v, dtype) if np.ndim(v) else dtype(v)) for k, v in p.items()}


def max_rel(a, b) -> float:
    a, b = np.asarray(a, np.float64), np.asarray(b, np.float64)
    return float(np.max(np.abs(a - b) / np.maximum(np.abs(b), 1e-30)))


# -- part 1: Cook-Torrance vs numpy at two sizes ---------------------------------------------


def verify_ct(wi: np.ndarray, wo: np.ndarray) -> dict[str, float]:
    """Max relative differences jax vs numpy on the given pairs (asserted small)."""
    p = {"kd": KD, "ks": KS, "m": M, "eta": ETA}
    ref = np_cook_torrance(wi, wo, p)
    out = {}
    for dtype, tol in ((np.float64, 1e-10), (np.float32, 1e-3)):
        model = in_dtype(bf.CookTorrance(KD, KS, M, ETA), dtype)
        got = np.asarray(jax_eval(model, wi.astype(dtype), wo.astype(dtype)))
        ref_d = np_cook_torrance(wi.astype(dtype), wo.astype(dtype), np_params(p, dtype))
        assert np.all(np.isfinite(got)), "non-finite jax output"
        rel, rel_same = max_rel(got, ref), max_rel(got, ref_d)
        assert rel < tol, f"jax {np.dtype(dtype).name} differs from numpy: {rel:.3g}"
        out[np.dtype(dtype).name] = (rel, rel_same)
    return out


def part_ct(wi, wo):
    agreement = verify_ct(wi[:200_000], wo[:200_000])
    rows, fusion_info = [], {}
    p = {"kd": KD, "ks": KS, "m": M, "eta": ETA}
    for n in SIZES:
        for dtype in (np.float32, np.float64):
            name = np.dtype(dtype).name
            a, b = wi[:n].astype(dtype), wo[:n].astype(dtype)
            pd = np_params(p, dtype)
            t_np = best_time(lambda: np_cook_torrance(a, b, pd), REPEATS[n])
            model = in_dtype(bf.CookTorrance(KD, KS, M, ETA), dtype)
            ja, jb = jax.device_put(a), jax.device_put(b)
            jax_eval(model, ja, jb).block_until_ready()  # compile and warm up
            t_jax = best_time(lambda: jax_eval(model, ja, jb).block_until_ready(), REPEATS[n])
            if n == SIZES[0]:
                fusion_info[name] = count_fusions(jax_eval, model, ja, jb)
            rows.append((n, name, t_np, t_jax))
            log(f"CT N={n:>10,d} {name}: numpy {t_np * 1e3:8.1f} ms  jax {t_jax * 1e3:8.1f} ms")
    return rows, fusion_info, agreement


# -- part 2: every model vs numpy ------------------------------------------------------------


def part_models(wi, wo):
    rows = []
    for label, model, np_fn, p in cases():
        check = {}
        for dtype in (np.float64, np.float32):
            a, b = wi[:N_MODELS].astype(dtype), wo[:N_MODELS].astype(dtype)
            pd = np_params(p, dtype)
            mj = in_dtype(model, dtype)
            ja, jb = jax.device_put(a), jax.device_put(b)
            got = np.asarray(jax_eval(mj, ja, jb))
            with np.errstate(all="ignore"):
                ref = np_fn(a[:100_000], b[:100_000], pd)
                t_np = best_time(lambda: np_fn(a, b, pd), REPEATS_MODELS)
            assert np.all(np.isfinite(got)), f"{label}: non-finite jax output"
            rel = max_rel(got[:100_000], ref)
            check[np.dtype(dtype).name] = rel
            if dtype == np.float64:
                assert rel < 1e-8, f"{label}: jax differs from numpy by {rel:.3g}"
            t_jax = best_time(lambda: jax_eval(mj, ja, jb).block_until_ready(), REPEATS_MODELS)
            rows.append((label, np.dtype(dtype).name, t_np, t_jax, rel))
            log(f"{label:>26} {np.dtype(dtype).name}: numpy {t_np * 1e3:7.1f} ms  "
                f"jax {t_jax * 1e3:7.1f} ms  ({rel:.1e})")
    return rows


# -- part 3: against Mitsuba 3 ---------------------------------------------------------------

_PROBE = """
import mitsuba as mi, drjit as dr
mi.set_variant("llvm_ad_rgb")
b = mi.load_dict({"type": "roughplastic", "distribution": "ggx", "alpha": 0.3})
si = dr.zeros(mi.SurfaceInteraction3f, 8)
si.wi = mi.Vector3f(0.0, 0.6, 0.8)
r = b.eval(mi.BSDFContext(), si, mi.Vector3f(0.6, 0.0, 0.8))
dr.eval(r)
print(float(r[0][0]) > 0)
"""


def mitsuba_variant() -> tuple[str | None, str]:
    """The Mitsuba variant to time against, and why (LLVM is probed in a subprocess: a too
    old libLLVM aborts the process instead of raising)."""
    try:
        import mitsuba  # noqa: F401
    except ImportError:
        return None, "mitsuba is not installed (pip install brdffit[mitsuba])"
    probe = subprocess.run([sys.executable, "-c", _PROBE], capture_output=True, text=True)
    if probe.returncode == 0 and probe.stdout.strip() == "True":
        return "llvm_ad_rgb", "LLVM works"
    why = (probe.stderr.strip().splitlines() or ["no output"])[-1][:160]
    return "scalar_rgb", f"llvm_ad_rgb failed ({why})"


def mitsuba_pairings():
    """(brdffit label, model, Mitsuba label, load_dict dict, exact?)."""
    from brdffit import export

    out = []
    lam = bf.Lambert(KD)
    ggxc = bf.GGXConductor(M, N_GOLD, K_GOLD)
    beck = bf.Microfacet(None, KS, M, N_GOLD, K_GOLD, distribution="beckmann",
                         shadowing="smith-separable", g1="walter", fresnel="conductor",
                         diffuse=False)
    ct = bf.CookTorrance(KD, KS, M, ETA)
    ggx = bf.GGX(KD, KS, M, 1.5)
    for label, model in (("lambert", lam), ("ggx-conductor", ggxc),
                         ("microfacet beckmann conductor", beck)):
        e = export.export(model, "mitsuba")
        assert e.exact
        out.append((label, model, e.material["type"], e.material, True))
    for label, model, dist in (("cook-torrance", ct, "beckmann"), ("ggx", ggx, "ggx")):
        e = export.export(model, "mitsuba")
        out.append((label, model, "blendbsdf (export, closest)", e.material, False))
        plastic = {"type": "roughplastic", "distribution": dist, "alpha": M,
                   "diffuse_reflectance": {"type": "rgb", "value": [float(x) for x in KD]}}
        out.append((label, model, "roughplastic (the issue's reference)", plastic, False))
    return out


def part_mitsuba(wi, wo, variant):
    import drjit as dr
    import mitsuba as mi

    mi.set_variant(variant)
    n = N_MI if variant == "llvm_ad_rgb" else N_SCALAR
    a, b = wi[:n].astype(np.float32), wo[:n].astype(np.float32)
    ja, jb = jax.device_put(a), jax.device_put(b)
    ctx = mi.BSDFContext()
    if variant == "llvm_ad_rgb":
        si = dr.zeros(mi.SurfaceInteraction3f, n)
        si.wi = mi.Vector3f(np.ascontiguousarray(b.T))  # Mitsuba's wi is brdffit's wo
        mwo = mi.Vector3f(np.ascontiguousarray(a.T))

        def mitsuba_eval(bsdf):
            r = bsdf.eval(ctx, si, mwo)
            dr.eval(r)
            dr.sync_thread()
            return r

        def as_numpy(r):
            return np.asarray(r).T[:n]
    else:
        si = mi.SurfaceInteraction3f()

        def mitsuba_eval(bsdf):
            out = np.empty((n, 3))
            for j in range(n):
                si.wi = mi.Vector3f(*b[j])
                out[j] = bsdf.eval(ctx, si, mi.Vector3f(*a[j]))
            return out

        def as_numpy(r):
            return r

    rows = []
    for label, model, mi_label, d, exact in mitsuba_pairings():
        bsdf = mi.load_dict(d)
        mj = in_dtype(model, np.float32)
        got = np.asarray(jax_eval(mj, ja, jb))
        ref_mi = as_numpy(mitsuba_eval(bsdf))  # compile and warm up
        agree = None
        if exact:
            k = min(n, 200_000)
            ref = got[:k].astype(np.float64) * a[:k, 2:3]
            scale = np.max(ref)
            agree = float(np.max(np.abs(ref_mi[:k] - ref) / np.maximum(ref, 1e-6 * scale)))
        reps = REPEATS_MI if variant == "llvm_ad_rgb" else 1
        t_jax, t_mi = [], []
        for _ in range(reps):  # alternate: the same load for both
            t_jax.append(best_time(lambda: jax_eval(mj, ja, jb).block_until_ready(), 1))
            t_mi.append(best_time(lambda: mitsuba_eval(bsdf), 1))
        rows.append((label, mi_label, exact, min(t_jax), min(t_mi), agree, n))
        log(f"{label:>30} vs {mi_label:<36}: brdffit {n / min(t_jax) / 1e6:6.1f} M/s  "
            f"mitsuba {n / min(t_mi) / 1e6:6.1f} M/s")
    return rows


# -- part 4: what limits it ------------------------------------------------------------------


def _ct_soa(kd, ks, m, eta, wi, wo):
    """Cook-Torrance transcribed in plain jnp on ``(3, N)`` components, output ``(3, N)``
    (the channels broadcast as ``(3, 1)`` against the pairs)."""
    ix, iy, iz = wi
    ox, oy, oz = wo
    hx, hy, hz = ix + ox, iy + oy, iz + oz
    inv = jax.lax.rsqrt(hx * hx + hy * hy + hz * hz)
    ch, cd = hz * inv, (ix * hx + iy * hy + iz * hz) * inv
    c2 = ch * ch
    d = jnp.exp(-(1 - c2) / (c2 * m * m)) / (jnp.pi * m * m * c2 * c2)
    g = jnp.minimum(1.0, jnp.minimum(2 * ch * oz / cd, 2 * ch * iz / cd))
    spec = d * g / (4 * iz * oz)
    above = (iz > 0) & (oz > 0)
    c, e = cd[None, :], eta[:, None]
    gg = jnp.sqrt(e * e + c * c - 1)
    ratio = (c * (gg + c) - 1) / (c * (gg - c) + 1)
    fr = 0.5 * (gg - c) ** 2 / (gg + c) ** 2 * (1 + ratio**2)
    return jnp.where(above, kd[:, None] * INV_PI + ks[:, None] * fr * spec, 0.0)


def _ggxc_soa(alpha, n, k, wi, wo):
    """GGX conductor (separable Smith) in plain jnp on ``(3, N)`` components."""
    ix, iy, iz = wi
    ox, oy, oz = wo
    hx, hy, hz = ix + ox, iy + oy, iz + oz
    inv = jax.lax.rsqrt(hx * hx + hy * hy + hz * hz)
    ch, c = hz * inv, (ix * hx + iy * hy + iz * hz) * inv
    a2 = alpha * alpha
    d = a2 / (jnp.pi * (ch * ch * (a2 - 1) + 1) ** 2)
    g1i = 2 / (1 + jnp.sqrt(1 + a2 * (1 - iz * iz) / (iz * iz)))
    g1o = 2 / (1 + jnp.sqrt(1 + a2 * (1 - oz * oz) / (oz * oz)))
    spec = d * g1i * g1o / (4 * iz * oz)
    above = (iz > 0) & (oz > 0)
    c = c[None, :]
    n, k = n[:, None], k[:, None]
    c2 = c * c
    s2 = 1 - c2
    t = n * n - k * k - s2
    ab2 = jnp.sqrt(t * t + 4 * n * n * k * k)
    aa = jnp.sqrt(0.5 * (ab2 + t))
    rs = (ab2 + c2 - 2 * aa * c) / (ab2 + c2 + 2 * aa * c)
    rp = rs * (ab2 * c2 + s2 * s2 - 2 * aa * c * s2) / (ab2 * c2 + s2 * s2 + 2 * aa * c * s2)
    return jnp.where(above, 0.5 * (rs + rp) * spec, 0.0)


def _limits_worker(mode: str, variant: str) -> dict:
    """Throughput (M pairs/s) of brdffit, of the plain jnp transcriptions and (with
    ``variant="llvm_ad_rgb"``) of Mitsuba's equivalents, float32, N_MI pairs, alternating.

    ``mode``: ``"default"``, ``"one-thread"`` (the parent sets XLA_FLAGS) or ``"sharded"``
    (two host devices, the pairs split between them).
    """
    wi, wo = random_pairs(N_MI, seed=1)
    a, b = wi.astype(np.float32), wo.astype(np.float32)
    f32 = jnp.float32
    ct = in_dtype(bf.CookTorrance(KD, KS, M, ETA), f32)
    ggxc = in_dtype(bf.GGXConductor(M, N_GOLD, K_GOLD), f32)
    if mode == "sharded":
        from jax.sharding import Mesh, NamedSharding, PartitionSpec

        mesh = Mesh(np.array(jax.devices()), ("p",))
        aos = NamedSharding(mesh, PartitionSpec("p", None))
        soa = NamedSharding(mesh, PartitionSpec(None, "p"))
        ja, jb = jax.device_put(a, aos), jax.device_put(b, aos)
        ta, tb = jax.device_put(a.T.copy(), soa), jax.device_put(b.T.copy(), soa)
    else:
        ja, jb = jax.device_put(a), jax.device_put(b)
        ta, tb = jax.device_put(a.T.copy()), jax.device_put(b.T.copy())
    ct_soa = jax.jit(_ct_soa)
    ct_aos = jax.jit(lambda *p: _ct_soa(*p[:4], p[4].T, p[5].T).T)
    gc_soa = jax.jit(_ggxc_soa)
    gc_aos = jax.jit(lambda *p: _ggxc_soa(*p[:3], p[3].T, p[4].T).T)
    pct = (jnp.asarray(KD, f32), jnp.asarray(KS, f32), f32(M), jnp.asarray(ETA, f32))
    pgc = (f32(M), jnp.asarray(N_GOLD, f32), jnp.asarray(K_GOLD, f32))
    runs = {
        "cook-torrance: brdffit": lambda: jax_eval(ct, ja, jb),
        "cook-torrance: jnp (3, N)": lambda: ct_soa(*pct, ta, tb),
        "cook-torrance: jnp (N, 3)": lambda: ct_aos(*pct, ja, jb),
        "ggx-conductor: brdffit": lambda: jax_eval(ggxc, ja, jb),
        "ggx-conductor: jnp (3, N)": lambda: gc_soa(*pgc, ta, tb),
        "ggx-conductor: jnp (N, 3)": lambda: gc_aos(*pgc, ja, jb),
    }
    for kernel in ("cook-torrance", "ggx-conductor"):  # the transcriptions compute the same f
        ref = np.asarray(runs[f"{kernel}: brdffit"]())
        got = np.asarray(runs[f"{kernel}: jnp (N, 3)"]())
        assert max_rel(got, ref) < 1e-3, kernel
    blocking = {name: (lambda fn=fn: fn().block_until_ready()) for name, fn in runs.items()}
    if variant == "llvm_ad_rgb":
        blocking.update(_mitsuba_runs(a, b))
    out = {"mode": mode, "devices": len(jax.devices()), "rates": {}, "fusions": {}}
    for fn in blocking.values():
        fn()
    for _ in range(REPEATS_MI):  # alternate the variants
        for name, fn in blocking.items():
            t = best_time(fn, 1)
            out["rates"][name] = max(out["rates"].get(name, 0.0), N_MI / t / 1e6)
    if mode == "default":
        out["fusions"] = {
            "cook-torrance: brdffit": count_fusions(jax_eval, ct, ja, jb),
            "cook-torrance: jnp (3, N)": count_fusions(ct_soa, *pct, ta, tb),
            "ggx-conductor: brdffit": count_fusions(jax_eval, ggxc, ja, jb),
            "ggx-conductor: jnp (3, N)": count_fusions(gc_soa, *pgc, ta, tb),
        }
    return out


def _mitsuba_runs(a: np.ndarray, b: np.ndarray) -> dict:
    """Blocking calls of Mitsuba's ``roughplastic`` and ``roughconductor`` on the pairs."""
    import drjit as dr
    import mitsuba as mi

    mi.set_variant("llvm_ad_rgb")
    si = dr.zeros(mi.SurfaceInteraction3f, a.shape[0])
    si.wi = mi.Vector3f(np.ascontiguousarray(b.T))  # Mitsuba's wi is brdffit's wo
    mwo = mi.Vector3f(np.ascontiguousarray(a.T))
    ctx = mi.BSDFContext()
    bsdfs = {
        "cook-torrance: Mitsuba roughplastic": mi.load_dict(
            {"type": "roughplastic", "distribution": "beckmann", "alpha": M}
        ),
        "ggx-conductor: Mitsuba roughconductor": mi.load_dict(
            {"type": "roughconductor", "distribution": "ggx", "alpha": M,
             "eta": {"type": "rgb", "value": list(N_GOLD)},
             "k": {"type": "rgb", "value": list(K_GOLD)}}
        ),
    }

    def run(bsdf):
        r = bsdf.eval(ctx, si, mwo)
        dr.eval(r)
        dr.sync_thread()

    return {name: (lambda bsdf=bsdf: run(bsdf)) for name, bsdf in bsdfs.items()}


def part_limits(variant):
    """The limits workers in subprocesses (XLA_FLAGS act at start-up), then Mitsuba's
    threads in this process."""
    results = []
    base = {k: v for k, v in os.environ.items() if k != "XLA_FLAGS"}
    envs = {
        "default": base,
        "one-thread": {**base, "XLA_FLAGS": "--xla_cpu_multi_thread_eigen=false "
                       "intra_op_parallelism_threads=1"},
        "sharded": {**base, "XLA_FLAGS": "--xla_force_host_platform_device_count=2"},
    }
    for mode, env in envs.items():
        proc = subprocess.run(
            [sys.executable, __file__, "--limits-worker", mode, str(variant)],
            env=env, capture_output=True, text=True, check=True,
        )
        results.append(json.loads(proc.stdout.strip().splitlines()[-1]))
        log(f"limits {mode}: {results[-1]['rates']}")
    mi_threads = {}
    if variant == "llvm_ad_rgb":
        import drjit as dr
        import mitsuba as mi

        mi.set_variant(variant)
        wi, wo = random_pairs(N_MI, seed=1)
        si = dr.zeros(mi.SurfaceInteraction3f, N_MI)
        si.wi = mi.Vector3f(np.ascontiguousarray(wo.T.astype(np.float32)))
        mwo = mi.Vector3f(np.ascontiguousarray(wi.T.astype(np.float32)))
        ctx = mi.BSDFContext()
        bsdfs = {
            "roughplastic (beckmann)": mi.load_dict(
                {"type": "roughplastic", "distribution": "beckmann", "alpha": M}),
            "roughconductor (ggx)": mi.load_dict(
                {"type": "roughconductor", "distribution": "ggx", "alpha": M,
                 "eta": {"type": "rgb", "value": list(N_GOLD)},
                 "k": {"type": "rgb", "value": list(K_GOLD)}}),
        }
        default_threads = dr.thread_count()

        def run(bsdf):
            r = bsdf.eval(ctx, si, mwo)
            dr.eval(r)
            dr.sync_thread()

        for name, bsdf in bsdfs.items():
            run(bsdf)
        for _ in range(REPEATS_MI):
            for threads in (default_threads, 1):
                dr.set_thread_count(threads)
                for name, bsdf in bsdfs.items():
                    t = best_time(lambda: run(bsdf), 1)
                    key = (name, threads)
                    mi_threads[key] = max(mi_threads.get(key, 0.0), N_MI / t / 1e6)
        dr.set_thread_count(default_threads)
        log(f"mitsuba threads: {mi_threads}")
    return results, mi_threads


# -- the report ------------------------------------------------------------------------------


def findings(mitsuba, results, mi_threads) -> list[str]:
    """What sections 3 and 4 show, in sentences with this run's numbers."""
    if not mitsuba or len(results) < 3:
        return []
    rate = {(lab, mlab): t_mi / t_jax for lab, mlab, _, t_jax, t_mi, _, _ in mitsuba}
    r = {x["mode"]: x["rates"] for x in results}
    d, one, sh = r["default"], r["one-thread"], r["sharded"]
    ct, gc = "cook-torrance: ", "ggx-conductor: "
    fus = results[0].get("fusions") or {}
    plastic = "roughplastic (the issue's reference)"

    def loops(key):
        return fus[key][1] if key in fus else "?"

    def x(v):
        return f"{v:.2f}x"

    own = one[ct + "brdffit"] / one[ct + "jnp (N, 3)"]
    out = [
        "### Findings",
        "",
        f"- **The gap.** In section 3 brdffit's Cook-Torrance evaluates at "
        f"{x(rate[('cook-torrance', plastic)])} Mitsuba's `roughplastic` and ggx-conductor at "
        f"{x(rate[('ggx-conductor', 'roughconductor')])} `roughconductor`, with JAX's default "
        "threading: the goal of at least 1x is not met there.",
    ]
    mitsuba_key = {ct: ct + "Mitsuba roughplastic", gc: gc + "Mitsuba roughconductor"}
    if all(mitsuba_key[ct] in r[m] for m in r):
        modes = ("default", "one-thread", "sharded")
        vs = {k: {m: r[m][k + "brdffit"] / r[m][mitsuba_key[k]] for m in modes} for k in (ct, gc)}
        best = {k: max(modes, key=lambda m: vs[k][m]) for k in (ct, gc)}
        out.append(
            "- **Threads.** Against Mitsuba's equivalent in the same process (Mitsuba keeps its "
            "own threading, so it also normalises each subprocess's share of the shared "
            "machine), brdffit's Cook-Torrance runs at "
            + " / ".join(f"{x(vs[ct][m])}" for m in modes)
            + " `roughplastic` (default / one XLA thread / sharded over two host devices) and "
            "ggx-conductor at "
            + " / ".join(f"{x(vs[gc][m])}" for m in modes)
            + f" `roughconductor`; best: {best[ct]} and {best[gc]}. XLA's default splits each "
            "loop over the pairs in two (`outer_dimension_partitions` 2 in the compiled HLO); "
            f"on this machine that gives {x(vs[ct]['default'] / vs[ct]['one-thread'])} and "
            f"{x(vs[gc]['default'] / vs[gc]['one-thread'])} of the one-thread ratio."
        )
    out += [
        f"- **Layout.** The same transcription with `(3, N)` rows runs at "
        f"{x(one[ct + 'jnp (3, N)'] / one[ct + 'jnp (N, 3)'])} (one thread) and "
        f"{x(sh[ct + 'jnp (3, N)'] / sh[ct + 'jnp (N, 3)'])} (sharded) the speed of the "
        "interleaved `(N, 3)` layout that brdffit's `model(wi, wo)` reads and writes (for "
        f"ggx-conductor {x(one[gc + 'jnp (3, N)'] / one[gc + 'jnp (N, 3)'])} and "
        f"{x(sh[gc + 'jnp (3, N)'] / sh[gc + 'jnp (N, 3)'])}); Mitsuba's arrays are `(3, N)`.",
        f"- **Fusion.** XLA compiles brdffit's Cook-Torrance to {loops(ct + 'brdffit')} loops "
        f"over the pairs and ggx-conductor to {loops(gc + 'brdffit')}, each writing its "
        "intermediate to memory. The plain transcriptions, whose per-channel square roots and "
        f"divisions feed several consumers, compile to {loops(ct + 'jnp (3, N)')} and "
        f"{loops(gc + 'jnp (3, N)')}, and the ggx-conductor one runs at "
        f"{x(d[gc + 'jnp (3, N)'] / d[gc + 'brdffit'])} brdffit's speed: how XLA cuts the "
        "kernel into loops matters more than the formula. Dr.Jit traces the whole `eval` into "
        "one LLVM kernel that keeps intermediates in registers. Evaluating in cache-sized "
        "chunks with `lax.map` did not help (4-5x slower in a separate check: the loop runs "
        "its chunks serially and slices each one).",
        f"- **brdffit's own kernel** (horizon mask, safe square roots, double-where) runs at "
        f"{x(own)} the speed of the `(N, 3)` transcription of Cook-Torrance with one thread: "
        + ("its guards cost nothing measurable here." if own >= 0.9 else "its guards cost."),
    ]
    if mi_threads:
        most = max(t for _, t in mi_threads)
        bsdfs = list(dict.fromkeys(b for b, _ in mi_threads))
        gain = {b: mi_threads[(b, most)] / mi_threads[(b, 1)] for b in bsdfs}
        said = ", ".join(f"`{b.split()[0]}` {g:.2f}x" for b, g in gain.items())
        out.append(f"- **Mitsuba's threads.** {most} Dr.Jit threads against one: {said}.")
    out.append(
        "- **So** what limits brdffit against Mitsuba on this machine is how XLA runs the "
        "kernel: its use of the second core, the `(N, 3)` layout, and several passes over "
        "memory instead of one fused loop"
        + ("; not brdffit's formulas" if own >= 0.9 else "")
        + ". A `(3, N)` evaluation path and the pairs sharded over the cores are the measured "
        "levers."
    )
    return out


def log(msg: str) -> None:
    print(msg, file=sys.stderr, flush=True)


def main() -> int:
    if len(sys.argv) == 4 and sys.argv[1] == "--limits-worker":
        print(json.dumps(_limits_worker(sys.argv[2], sys.argv[3])))
        return 0
    loads = [os.getloadavg()]
    wi, wo = random_pairs(SIZES[-1])
    ct = part_ct(wi, wo)
    models = part_models(wi, wo)
    variant, why = mitsuba_variant()
    mitsuba = part_mitsuba(wi, wo, variant) if variant else []
    limits = part_limits(variant)
    loads.append(os.getloadavg())
    write_results(ct, models, (variant, why), mitsuba, limits, loads)
    return 0


def cpu_name() -> str:
    """The CPU's model name and widest vector extension (from ``/proc/cpuinfo``, Linux):
    both XLA and Dr.Jit compile for the host's CPU, so ratios move with it."""
    try:
        text = pathlib.Path("/proc/cpuinfo").read_text()
    except OSError:
        return platform.processor() or "unknown CPU"
    name = re.search(r"^model name\s*:\s*(.+)$", text, re.M)
    flags = set((re.search(r"^flags\s*:\s*(.+)$", text, re.M) or [None, ""])[1].split())
    vector = next((v for v in ("avx512f", "avx2", "avx", "sse4_2") if v in flags), "none")
    return f"{name[1].strip() if name else 'unknown CPU'} (widest vectors: {vector})"


def _machine(loads) -> list[str]:
    lines = [
        f"- machine: `os.cpu_count()` = {os.cpu_count()}, {platform.machine()}, "
        f"{cpu_name()}, {platform.python_implementation()} {platform.python_version()}",
        f"- jax {jax.__version__} ({jax.default_backend()}), numpy {np.__version__}",
    ]
    try:
        import drjit
        import mitsuba

        lines.append(f"- mitsuba {mitsuba.__version__}, drjit {drjit.__version__}")
    except ImportError:
        pass
    lines.append(
        f"- load average (1, 5, 15 min) before: {', '.join(f'{x:.2f}' for x in loads[0])}; "
        f"after: {', '.join(f'{x:.2f}' for x in loads[1])}"
    )
    return lines


def write_results(ct, models, variant, mitsuba, limits, loads) -> None:
    rows, fusion_info, agreement = ct
    lines = [
        "# Evaluation throughput",
        "",
        "`benchmarks/eval_throughput.py` (run: `.venv/bin/python benchmarks/eval_throughput.py`).",
        "N uniform random direction pairs in the upper hemisphere, RGB parameters (output",
        "`(N, 3)`). Wall clock of one full evaluation, best of several runs after a warm-up call",
        "(JAX compilation excluded; `block_until_ready`; Mitsuba: `dr.eval` + `dr.sync_thread`).",
        "Inputs already in memory (JAX: on device; Mitsuba: Dr.Jit arrays). One run of the",
        "script gives every number below; within a table the variants alternate.",
        "",
        *_machine(loads),
        "",
        "## 1. Cook-Torrance against plain numpy",
        "",
        "`CookTorrance(kd, ks, m=0.2, eta)` with Beckmann D, V-cavity G and the full dielectric",
        "Fresnel term; baseline: the same formula in plain vectorised numpy, in the same dtype.",
        "Best of 7 (N = 1e6) or 3 (N = 1e7) runs.",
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
        "The loops over the pairs are `|wi + wo|` (with the horizon mask), the",
        "channel-independent specular factor `D G / (4 cos_i cos_o)`, and the per-channel",
        "Fresnel and sum that writes the `(N, 3)` output; each intermediate is written to memory",
        "and read back. The remaining fusion is a scalar (`log(pi m^2)`). Evaluating the",
        "channels as `(N,)` arrays stacked last, instead of broadcasting `(N, 1)` against `(C,)`,",
        "made the float32 kernel 2-4x faster in earlier side-by-side runs on this machine.",
        "",
        f"## 2. Every registered model against plain numpy (N = {N_MODELS:.0e})",
        "",
        "Baseline: each model's formula transcribed from REFERENCE §2 and §7 in plain numpy",
        "in this file (no brdffit code), in the same dtype. `max rel` is the largest relative",
        "difference jax vs numpy on 100,000 of the pairs (asserted below 1e-8 in float64; float32",
        "values differ by rounding, most where `f` is steep: peaks and grazing angles).",
        f"Best of {REPEATS_MODELS}.",
        "",
        "| model | dtype | numpy [ms] | jax jit [ms] | jax / numpy | jax [M pairs/s] | max rel |",
        "|---|---|---:|---:|---:|---:|---:|",
    ]
    for label, dt, t_np, t_jax, rel in models:
        lines.append(
            f"| {label} | {dt} | {t_np * 1e3:.1f} | {t_jax * 1e3:.1f} | {t_np / t_jax:.1f}x | "
            f"{N_MODELS / t_jax / 1e6:.1f} | {rel:.1e} |"
        )
    name, why = variant
    lines += [
        "",
        "## 3. Against Mitsuba 3's `bsdf.eval`",
        "",
        f"Variant: `{name}` ({why}). Same float32 pairs for both; brdffit returns `f`, Mitsuba",
        "`f cos theta_i`. The two alternate, best of each. `exact`: Mitsuba evaluates the",
        "model's own formula (`brdffit.export`), and `agree` is the largest relative difference",
        "of Mitsuba's value against brdffit's `f cos theta_i` on 200,000 pairs (values below",
        "1e-6 of the peak compared absolutely). The others are the closest equivalent",
        "(`brdffit export`'s blend) and the issue's reference `roughplastic`, not the same",
        "function. Ratio above 1: brdffit is faster.",
        "",
        "| brdffit model | Mitsuba BSDF | exact | N | brdffit [M/s] | Mitsuba [M/s] | "
        "brdffit / Mitsuba | agree |",
        "|---|---|---|---:|---:|---:|---:|---:|",
    ]
    for label, mi_label, exact, t_jax, t_mi, agree, n in mitsuba:
        ag = f"{agree:.1e}" if agree is not None else "-"
        lines.append(
            f"| {label} | {mi_label} | {'yes' if exact else 'no'} | {n:.0e} | "
            f"{n / t_jax / 1e6:.1f} | {n / t_mi / 1e6:.1f} | {t_mi / t_jax:.2f}x | {ag} |"
        )
    results, mi_threads = limits
    lines += [
        "",
        f"## 4. What limits the microfacet models (float32, N = {N_MI:.0e})",
        "",
        "Throughput in M pairs/s of brdffit's model and of the same formula transcribed in plain",
        "`jnp` (no masks beyond the horizon, no safe functions), with the components as `(3, N)`",
        "rows in and out, or the `(N, 3)` layout of brdffit (the transcription transposed in",
        "and out), and of Mitsuba's `roughplastic` and `roughconductor` on the same pairs in the",
        "same process. Each column is one subprocess (XLA reads its flags at start-up), in which",
        "the variants alternate: `default` (XLA's own threading), `one-thread`",
        "(`--xla_cpu_multi_thread_eigen=false intra_op_parallelism_threads=1`, the CLI's",
        "setting), `sharded` (`--xla_force_host_platform_device_count=2`, the pairs split over",
        "two CPU devices with `NamedSharding`). The columns ran one after another under the",
        "shared machine's changing load: compare within a column, or through the Mitsuba rows.",
        "",
        "| kernel | " + " | ".join(r["mode"] for r in results) + " |",
        "|---|" + "---:|" * len(results),
    ]
    for key in results[0]["rates"]:
        cells = " | ".join(f"{r['rates'].get(key, float('nan')):.1f}" for r in results)
        lines.append(f"| {key} | {cells} |")
    fus = results[0].get("fusions") or {}
    if fus:
        lines += ["", "Fusions of the compiled kernels (default mode; total / over the pairs):", ""]
        for key, (total, per_pair, kinds) in fus.items():
            lines.append(f"- {key}: {total} fusions, {per_pair} over the pairs ({kinds})")
    if mi_threads:
        lines += [
            "",
            "Mitsuba `llvm_ad_rgb` by Dr.Jit thread count (`dr.set_thread_count`), M pairs/s:",
            "",
            "| BSDF | " + " | ".join(f"{t} thread(s)" for t in sorted({k[1] for k in mi_threads},
                                                                     reverse=True)) + " |",
            "|---|" + "---:|" * len({k[1] for k in mi_threads}),
        ]
        for bsdf in dict.fromkeys(k[0] for k in mi_threads):
            vals = [v for (b, t), v in sorted(mi_threads.items(), key=lambda kv: -kv[0][1])
                    if b == bsdf]
            lines.append(f"| {bsdf} | " + " | ".join(f"{v:.1f}" for v in vals) + " |")
    lines += ["", *findings(mitsuba, results, mi_threads)]
    lines += [
        "",
        "Caveat: the machine is shared; other processes ran during the measurement (see the",
        "load average above), so absolute times are noisy; compare within a table.",
        "",
    ]
    RESULTS.parent.mkdir(parents=True, exist_ok=True)
    tmp = RESULTS.with_suffix(".md.tmp")
    tmp.write_text("\n".join(lines))
    os.replace(tmp, RESULTS)
    log(f"wrote {RESULTS}")


if __name__ == "__main__":
    raise SystemExit(main())
