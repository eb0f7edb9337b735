"""Scene ΔE00 on a mesh (an OBJ object): :func:`brdffit.fidelity`'s protocol with the
Phong-shaded mesh in place of the ray-cast sphere, which is all fidelity renders.

The same steps: lit pixels where some light has both cosines above 0.02 (a probe BRDF
rendered at unit power), one exposure for both images from the reference's
99th-percentile luminance (or the scene's fixed one), and ΔE00 per lit pixel by
:func:`brdffit.delta_e00`.
"""

from __future__ import annotations

import equinox as eqx
import numpy as np

from ..render import DirectionalLight, Fidelity, PointLight, Scene, delta_e00, phong_shading

__all__ = ["mesh_fidelity"]


class _Probe(eqx.Module):
    """1 where both local cosines exceed ``threshold``, else 0."""

    threshold: float = eqx.field(static=True)

    def __call__(self, wi, wo):
        ok = (wi[..., 2] > self.threshold) & (wo[..., 2] > self.threshold)
        return ok[..., None].astype(wi.dtype)


def _unit(light):
    if isinstance(light, DirectionalLight):
        return DirectionalLight(np.asarray(light.direction), 1.0)
    return PointLight(np.asarray(light.position), 1.0)


def _luminance(rgb):
    import colour

    with colour.domain_range_scale("reference"):
        return np.asarray(colour.RGB_to_XYZ(rgb, "sRGB"))[..., 1]


def mesh_fidelity(reference, model, spec, *, target_y=None, dtype=np.float32, lit_cos=0.02):
    """:class:`brdffit.Fidelity` of ``model`` against ``reference`` on ``spec.mesh``."""
    scene, size, mesh = spec.scene, spec.size, spec.mesh
    probe = Scene(camera=scene.camera, lights=tuple(_unit(x) for x in scene.lights))
    lit = np.asarray(phong_shading(_Probe(lit_cos), mesh, probe, size=size, dtype=dtype))
    lit = lit[..., 0] > 0
    if not lit.any():
        raise ValueError(f"{spec.source}: object: the lights reach no visible pixel of the mesh.")
    imgs = []
    for m in (reference, model):
        img = np.asarray(phong_shading(m, mesh, scene, size=size, dtype=dtype), np.float64)
        imgs.append(np.repeat(img, 3, axis=-1) if img.shape[-1] == 1 else img)
    p = float(np.percentile(_luminance(imgs[0][lit]), 99.0))
    if not p > 0:
        raise ValueError(f"{spec.source}: the reference renders black on the mesh.")
    k = (0.8 if target_y is None else target_y) / p
    a, b = imgs[0] * k, imgs[1] * k
    if spec.clip:
        a, b = np.clip(a, 0, 1), np.clip(b, 0, 1)
    de = np.full(lit.shape, np.nan)
    de[lit] = delta_e00(a[lit], b[lit])
    v = de[lit]
    return Fidelity(
        delta_e_mean=float(v.mean()),
        delta_e_p95=float(np.percentile(v, 95)),
        delta_e_max=float(v.max()),
        exposure=float(k),
        n_lit=int(lit.sum()),
        delta_e=de,
        measured_image=a,
        fit_image=b,
        clipped=bool(spec.clip),
    )
