"""How far an exported material is from the model: RMS of ``f ci co`` over the hemisphere.

The exported material is evaluated by a plain numpy transcription of the renderer's own
definition (REFERENCE §8; :mod:`._mitsuba`, :mod:`._pbrt`, :mod:`._gltf` hold each one's),
written from the renderer's formulas and sharing no code with brdffit's kernels. The model is
evaluated by brdffit in float64. Both are evaluated on the same :data:`N_PAIRS` direction
pairs, each direction drawn with density ``cos theta / pi`` (fixed seed), and compared on
``g = f ci co``, the BRDF weighted by both cosines as light and view weight it in an image
(bounded at grazing angles, where ``f`` itself can diverge):

    rms_c = sqrt(mean((g_model,c - g_export,c)^2))          (sr^-1, per channel)
    relative_c = rms_c / sqrt(mean(g_model,c^2))

Mitsuba's ``bsdf.eval`` returns ``f ci`` (its ``wo`` is brdffit's ``wi``), so the same
number follows from it by one more factor ``co``; the tests check it that way.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

#: Direction pairs of the measure, and their seed.
N_PAIRS = 65536
SEED = 20260101

#: Below this relative RMS difference (float64) an export counts as exact.
EXACT_RTOL = 1e-9


def pairs(n: int = N_PAIRS, seed: int = SEED) -> tuple[np.ndarray, np.ndarray]:
    """``(wi, wo)``, each ``(n, 3)``: independent cosine-distributed directions (Malley's
    method: uniform on the unit disk, lifted to the hemisphere), never on the horizon."""
    rng = np.random.default_rng(seed)
    out = []
    for _ in range(2):
        u = rng.random((n, 2))
        r, phi = np.sqrt(u[:, 0]), 2.0 * np.pi * u[:, 1]
        z = np.sqrt(np.maximum(1.0 - r * r, 1e-12))  # at least 1e-6: above the horizon
        out.append(np.stack([r * np.cos(phi), r * np.sin(phi), z], axis=-1))
    return out[0], out[1]


#: Pairs per jitted call of :func:`model_f` (one compilation per model structure).
CHUNK = 8192


def _call(model, wi, wo):
    return model(wi, wo)


def model_f(model, wi: np.ndarray, wo: np.ndarray) -> np.ndarray:
    """brdffit's ``f`` in float64, ``(n, C)``, in jitted chunks of :data:`CHUNK` pairs."""
    import jax

    wi, wo = np.asarray(wi, np.float64), np.asarray(wo, np.float64)
    n = wi.shape[0]
    pad = -n % CHUNK
    if pad:  # the padding repeats a pair: same shape every call, values discarded
        wi = np.concatenate([wi, np.repeat(wi[:1], pad, 0)])
        wo = np.concatenate([wo, np.repeat(wo[:1], pad, 0)])
    with jax.enable_x64(True):
        fn = jax.jit(_call)
        out = [np.asarray(fn(model, wi[j : j + CHUNK], wo[j : j + CHUNK])) for j in
               range(0, wi.shape[0], CHUNK)]
    return np.concatenate(out)[:n]


@dataclass(frozen=True)
class Difference:
    """The measured difference, per channel: ``rms`` in sr^-1 and ``relative`` to the model."""

    rms: np.ndarray
    relative: np.ndarray
    n_pairs: int

    @property
    def exact(self) -> bool:
        return bool(np.all(self.relative <= EXACT_RTOL))

    def describe(self) -> str:
        rel = ", ".join(f"{100 * x:.3g}%" for x in self.relative)
        rms = ", ".join(f"{x:.4g}" for x in self.rms)
        return (
            f"measured RMS difference of f cos(theta_i) cos(theta_o) over the hemisphere "
            f"({self.n_pairs} cosine-distributed direction pairs): {rms} sr^-1 per channel, "
            f"{rel} of the model's RMS"
        )

    def to_dict(self) -> dict:
        return {
            "rms": [float(x) for x in self.rms],
            "relative": [float(x) for x in self.relative],
            "n_pairs": int(self.n_pairs),
        }


def difference(f_model: np.ndarray, f_export: np.ndarray) -> Difference:
    """:class:`Difference` of two ``(n, C)`` arrays of ``f ci co`` on the same pairs."""
    f_model = np.asarray(f_model, np.float64)
    f_export = np.broadcast_to(np.asarray(f_export, np.float64), f_model.shape)
    rms = np.sqrt(np.mean((f_model - f_export) ** 2, axis=0))
    level = np.sqrt(np.mean(f_model**2, axis=0))
    relative = np.where(level > 0, rms / np.where(level > 0, level, 1.0), rms)
    return Difference(rms, relative, f_model.shape[0])


# -- the renderers' terms, in numpy (REFERENCE §7.3, §7.4, §8) --------------------------------


def half_vector(wi: np.ndarray, wo: np.ndarray):
    """``(cos theta_h, wo.h)`` of each pair (``wi + wo`` normalised; pairs are never opposite)."""
    h = wi + wo
    h = h / np.linalg.norm(h, axis=-1, keepdims=True)
    return h[:, 2], np.sum(wo * h, axis=-1)


def tan2(cos: np.ndarray) -> np.ndarray:
    c2 = cos * cos
    return (1.0 - c2) / c2


def d_ggx(ch: np.ndarray, alpha: float) -> np.ndarray:
    """Trowbridge-Reitz: ``alpha^2 / (pi (ch^2 (alpha^2 - 1) + 1)^2)``."""
    a2 = alpha * alpha
    return a2 / (np.pi * (ch * ch * (a2 - 1.0) + 1.0) ** 2)


def d_beckmann(ch: np.ndarray, alpha: float) -> np.ndarray:
    """``exp(-tan^2 theta_h / alpha^2) / (pi alpha^2 ch^4)``."""
    return np.exp(-tan2(ch) / (alpha * alpha)) / (np.pi * alpha * alpha * ch**4)


def lambda_ggx(cos: np.ndarray, alpha: float) -> np.ndarray:
    return 0.5 * (np.sqrt(1.0 + alpha * alpha * tan2(cos)) - 1.0)


def g1_ggx(cos: np.ndarray, alpha: float) -> np.ndarray:
    return 1.0 / (1.0 + lambda_ggx(cos, alpha))


def g1_beckmann_walter(cos: np.ndarray, alpha: float) -> np.ndarray:
    """Walter et al. 2007's rational G1 (Mitsuba 3's Beckmann G1)."""
    with np.errstate(divide="ignore"):
        a = 1.0 / (alpha * np.sqrt(tan2(cos)))
    g = (3.535 * a + 2.181 * a * a) / (1.0 + 2.276 * a + 2.577 * a * a)
    return np.where(a < 1.6, g, 1.0)


def fresnel_conductor(c: np.ndarray, n: np.ndarray, k: np.ndarray) -> np.ndarray:
    """Exact unpolarised reflectance of ``n + ik`` at ``cos = c`` (REFERENCE §7.4); ``(N, C)``."""
    c = c[:, None]
    c2 = c * c
    s2 = 1.0 - c2
    t = n * n - k * k - s2
    ab2 = np.sqrt(t * t + 4.0 * n * n * k * k)
    a = np.sqrt(np.maximum(0.5 * (ab2 + t), 0.0))
    rs = (ab2 + c2 - 2.0 * a * c) / (ab2 + c2 + 2.0 * a * c)
    rp = rs * (ab2 * c2 + s2 * s2 - 2.0 * a * c * s2) / (ab2 * c2 + s2 * s2 + 2.0 * a * c * s2)
    return 0.5 * (rs + rp)


def fresnel_schlick(c: np.ndarray, f0: np.ndarray) -> np.ndarray:
    return f0 + (1.0 - f0) * (1.0 - c[:, None]) ** 5


def f0_from_eta(eta):
    return ((np.asarray(eta, np.float64) - 1.0) / (np.asarray(eta, np.float64) + 1.0)) ** 2


def eta_from_f0(f0):
    r = np.sqrt(np.asarray(f0, np.float64))
    return (1.0 + r) / (1.0 - r)
