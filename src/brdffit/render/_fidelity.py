r"""Fidelity of a fit judged on the rendered image: CIEDE2000 between two renders.

A fit minimises its own metric (a weighted, often log-compressed residual over the
measured samples). That number does not say whether the fit *looks* like the
material: a large residual at a grazing angle no one sees can count more than a
visible shift of the highlight's hue, and metrics of different compressions cannot
be compared at all. The judge used here is the one a viewer applies: render the
measured BRDF and the fit in the same scene, expose both alike, and measure the
perceptual colour difference per pixel with CIEDE2000 (ΔE00; about 1 is the
just-noticeable difference, 0.8 and 1.8 the 50:50 perceptibility and
acceptability thresholds, Paravina et al. 2015).

The protocol (:func:`fidelity`):

1. Render both with the exact ray-cast sphere (:func:`brdffit.exact`) in one scene.
2. Lit pixels: both cosines ``n.l`` and ``n.v`` above 0.02 for at least one light.
3. Exposure: one scale factor for both images, putting the measured image's
   99th-percentile luminance ``Y`` (over lit pixels) at ``Y = 0.8``.
4. Colour: linear sRGB -> XYZ -> CIELAB (D65, white ``Y = 1``) -> ΔE00 per lit
   pixel, all by colour-science; report the mean, the 95th percentile and the max.

No tonemap and no clipping by default (``clip=True`` clips both exposed images to
``[0, 1]`` first).
"""

from __future__ import annotations

import dataclasses
import math

import equinox as eqx
import jax.numpy as jnp
import numpy as np

from ._lights import DirectionalLight, PointLight
from ._scene import Scene, default_scene
from ._shading import exact

__all__ = ["Fidelity", "delta_e00", "fidelity", "fidelity_scene", "GRAZING_LIGHT_DIR"]

#: Angle of the grazing light from the view axis ``+z``, degrees.
GRAZING_ANGLE_DEG = 80.0
#: Direction toward the grazing light: 80 degrees from the view axis, at azimuth 225
#: degrees (lower left, opposite the key light's 45 degrees).
GRAZING_LIGHT_DIR = (
    math.sin(math.radians(GRAZING_ANGLE_DEG)) * math.cos(math.radians(225.0)),
    math.sin(math.radians(GRAZING_ANGLE_DEG)) * math.sin(math.radians(225.0)),
    math.cos(math.radians(GRAZING_ANGLE_DEG)),
)


def fidelity_scene() -> Scene:
    r"""The scene :func:`fidelity` uses by default: :func:`default_scene` plus a grazing light.

    - the default scene: orthographic camera looking down ``-z`` (``wo = (0, 0, 1)``),
      unit sphere, key light from ``normalize(1, 1, 2)`` with ``E = pi``;
    - a second directional light, also ``E = pi``, from
      :data:`GRAZING_LIGHT_DIR` = ``(sin 80° cos 225°, sin 80° sin 225°, cos 80°)``:
      80 degrees from the view axis, on the side opposite the key light.

    Why this light: the key light samples near-normal geometry only. It is 35 degrees
    from the view axis, so ``theta_d = 17.6°`` at every pixel (with a directional light
    and an orthographic camera, ``theta_d`` is half the light-view angle everywhere),
    and the crescent at the lower left, where it does not reach, is never compared.
    The grazing light lights that crescent, so the two lights together cover the whole
    visible disk; it meets the sphere's centre at ``theta_i`` of 80 to 90 degrees and the
    lower-left rim at grazing view (``theta_o`` toward 90), at ``theta_d = 40°``, with
    its highlight 40 degrees from the centre (projected radius 0.64, inside the disk).
    The shadowing-masking term, the growth of ``1/(cos theta_i cos theta_o)``, the
    diffuse falloff at grazing angles and Fresnel at the larger difference angle then
    show, which the key light alone hides (Schlick against the dielectric Fresnel on a
    Cook-Torrance differs about 25 times more in mean ΔE00 with this light than without).
    Below 90 degrees the light stays in front of the sphere's terminator plane; a light
    further behind stresses Fresnel harder (larger ``theta_d``) but pushes its highlight
    toward the silhouette.
    """
    base = default_scene()
    return Scene(
        camera=base.camera,
        lights=base.lights + (DirectionalLight(GRAZING_LIGHT_DIR, np.pi),),
        ambient=base.ambient,
    )


@dataclasses.dataclass(frozen=True, eq=False)
class Fidelity:
    """CIEDE2000 between a measured and a fitted render (:func:`fidelity`).

    Attributes:
        delta_e_mean: mean ΔE00 over the lit pixels.
        delta_e_p95: 95th percentile of ΔE00 over the lit pixels.
        delta_e_max: largest ΔE00 over the lit pixels.
        exposure: the scale factor applied to both linear images (not EV).
        n_lit: number of lit pixels.
        delta_e: ``(size, size)`` ΔE00 map, NaN outside the lit pixels.
        measured_image, fit_image: ``(size, size, 3)`` exposed linear sRGB images
            (clipped to ``[0, 1]`` when ``clipped``), as compared.
        clipped: whether both images were clipped to ``[0, 1]``.
    """

    delta_e_mean: float
    delta_e_p95: float
    delta_e_max: float
    exposure: float
    n_lit: int
    delta_e: np.ndarray
    measured_image: np.ndarray
    fit_image: np.ndarray
    clipped: bool = False

    def summary(self) -> str:
        """Two lines: the ΔE00 statistics, then the exposure and clipping."""
        tone = "clipped to [0, 1]" if self.clipped else "no clipping"
        return (
            f"dE00 (CIEDE2000) over {self.n_lit} lit pixels: mean {self.delta_e_mean:.3g}, "
            f"p95 {self.delta_e_p95:.3g}, max {self.delta_e_max:.3g}\n"
            f"exposure x{self.exposure:.4g} ({math.log2(self.exposure):+.2f} EV; measured "
            f"99th-percentile Y -> 0.8), {tone}"
        )


def delta_e00(rgb_a, rgb_b) -> np.ndarray:
    r"""CIEDE2000 colour difference per pixel of two linear sRGB images.

    Args:
        rgb_a, rgb_b: linear (not gamma-encoded) sRGB, arrays of the same shape
            ``(..., 3)``, white at ``Y = 1``; values outside ``[0, 1]`` are used as they are.

    Returns:
        ΔE00, float64 ``(...)``. Converted by colour-science:
        ``RGB_to_XYZ(rgb, 'sRGB')``, ``XYZ_to_Lab(XYZ, D65)``,
        ``delta_E(Lab_a, Lab_b, method='CIE 2000')`` (Sharma, Wu & Dalal 2005).
    """
    a = np.asarray(rgb_a, np.float64)
    b = np.asarray(rgb_b, np.float64)
    for name, x in (("rgb_a", a), ("rgb_b", b)):
        if x.ndim < 1 or x.shape[-1] != 3:
            raise ValueError(f"`delta_e00({name})` must have shape (..., 3), got {x.shape}.")
    if a.shape != b.shape:
        raise ValueError(f"`delta_e00`: rgb_a {a.shape} and rgb_b {b.shape} differ in shape.")
    import colour

    d65 = colour.CCS_ILLUMINANTS["CIE 1931 2 Degree Standard Observer"]["D65"]
    with colour.domain_range_scale("reference"):  # Lab L in [0, 100], XYZ with white Y = 1
        lab_a = colour.XYZ_to_Lab(colour.RGB_to_XYZ(a, "sRGB"), d65)
        lab_b = colour.XYZ_to_Lab(colour.RGB_to_XYZ(b, "sRGB"), d65)
        return np.asarray(colour.delta_E(lab_a, lab_b, method="CIE 2000"), np.float64)


def auto_exposure(rgb, percentile: float = 99.0, target_y: float = 0.8) -> float:
    """The factor that takes the ``percentile``-th luminance ``Y`` of the linear sRGB
    pixels ``rgb`` (``(..., 3)``) to ``target_y``: :func:`fidelity`'s exposure. 0 when
    that luminance is not positive (a black image has no exposure)."""
    p = float(np.percentile(_luminance(np.asarray(rgb, np.float64)), percentile))
    return target_y / p if p > 0 else 0.0


def _luminance(rgb: np.ndarray) -> np.ndarray:
    """CIE Y of linear sRGB, by colour-science."""
    import colour

    with colour.domain_range_scale("reference"):
        return np.asarray(colour.RGB_to_XYZ(rgb, "sRGB"))[..., 1]


def _evaluable(name: str, obj):
    """The BRDF to render: ``obj`` itself when callable, else its ``.model`` (a FitResult)."""
    if not callable(obj) and hasattr(obj, "model"):
        obj = obj.model
    if not callable(obj):
        raise ValueError(
            f"`fidelity({name})` must be a BRDF model, a MerlTable, a callable f(wi, wo) "
            f"or an object with a `.model` (a FitResult), got {type(obj).__name__}."
        )
    return obj


class _LitProbe(eqx.Module):
    """A probe 'BRDF': 1 where both local cosines exceed ``threshold``, else 0."""

    threshold: float = eqx.field(static=True)

    def __call__(self, wi, wo):
        ok = (wi[..., 2] > self.threshold) & (wo[..., 2] > self.threshold)
        return ok[..., None].astype(wi.dtype)


def _unit_power(light):
    """The same light geometry with unit power, so that the probe's render is geometric."""
    if isinstance(light, DirectionalLight):
        return DirectionalLight(np.asarray(light.direction), 1.0)
    if isinstance(light, PointLight):
        return PointLight(np.asarray(light.position), 1.0)
    raise ValueError(f"`fidelity(scene)`: unsupported light {type(light).__name__}.")


def _lit_mask(scene: Scene, size: int, dtype, lit_cos: float) -> np.ndarray:
    """Pixels where some light has both cosines above ``lit_cos``, through the renderer.

    The probe is rendered with every light at unit power and no ambient term, so a
    pixel is positive exactly when it is lit by at least one light (each term is
    ``1 * E cos_i`` with ``cos_i > lit_cos > 0``); background pixels are 0.
    """
    probe_scene = Scene(
        camera=scene.camera, lights=tuple(_unit_power(x) for x in scene.lights), ambient=None
    )
    img = np.asarray(exact(_LitProbe(float(lit_cos)), None, probe_scene, size=size, dtype=dtype))
    return img[..., 0] > 0


def _render(name: str, model, scene: Scene, size: int, dtype) -> np.ndarray:
    img = np.asarray(exact(model, None, scene, size=size, dtype=dtype), np.float64)
    if img.ndim != 3 or img.shape[-1] not in (1, 3):
        raise ValueError(
            f"`fidelity({name})` must give 1 or 3 channels (grey or R, G, B), "
            f"got an image of shape {img.shape}."
        )
    return np.repeat(img, 3, axis=-1) if img.shape[-1] == 1 else img


def fidelity(
    measured,
    fit,
    scene: Scene | None = None,
    *,
    size: int = 160,
    clip: bool = False,
    dtype=np.float32,
    lit_cos: float = 0.02,
    percentile: float = 99.0,
    target_y: float = 0.8,
) -> Fidelity:
    r"""Render ``measured`` and ``fit`` alike and report their CIEDE2000 difference.

    Args:
        measured: the reference BRDF: a brdffit model, a :class:`brdffit.MerlTable`,
            any callable ``f(wi, wo) -> (..., C)`` (local frame, ``f`` in sr^-1 without
            the cosine, ``C`` 1 or 3), or an object with a ``.model`` (a ``FitResult``).
        fit: the fitted BRDF, any of the same.
        scene: camera and lights; ``None`` means :func:`fidelity_scene` (the default
            scene plus a light 80 degrees from the view axis; see there for why).
            ``brdffit.default_scene()`` gives the single-light protocol.
        size: image side in pixels.
        clip: clip both exposed images to ``[0, 1]`` before the colour conversion
            (default: no clipping, so highlights above white still count).
        dtype: float type of the renders (float32 by default, as a renderer would).
        lit_cos: a pixel is lit when ``n.l > lit_cos`` and ``n.v > lit_cos`` for at
            least one light (0.02: about 88.9 degrees).
        percentile, target_y: the exposure ``k = target_y / P`` where ``P`` is this
            percentile of the measured image's luminance ``Y`` over the lit pixels.

    Both images are rendered with the exact ray-cast sphere (:func:`brdffit.exact`),
    scaled by the same ``k`` (computed from ``measured`` alone), converted from
    linear sRGB to CIELAB (D65, white ``Y = 1``) and compared per lit pixel by
    :func:`delta_e00`. The lit mask comes from the renderer (a probe BRDF that is 1
    where both local cosines exceed ``lit_cos``), not from a second copy of the geometry.

    Returns:
        :class:`Fidelity`: mean, 95th percentile and max ΔE00 over the lit pixels,
        the exposure, the lit-pixel count, the ΔE00 map and both exposed images.

    Raises:
        ValueError: naming the argument, when ``measured`` or ``fit`` is not
            evaluable, ``size`` is not a positive integer, ``scene`` is not a Scene,
            no pixel is lit, or the measured image is black over the lit pixels (no
            exposure can be set).
    """
    measured = _evaluable("measured", measured)
    fit = _evaluable("fit", fit)
    if isinstance(size, bool) or not isinstance(size, int | np.integer) or size <= 0:
        raise ValueError(f"`fidelity(size)` must be a positive integer, got {size!r}.")
    size = int(size)
    if scene is None:
        scene = fidelity_scene()
    if not isinstance(scene, Scene):
        raise ValueError(f"`fidelity(scene)` must be a Scene or None, got {type(scene).__name__}.")
    if not scene.lights:
        raise ValueError("`fidelity(scene)` has no lights.")
    for name, value, ok in (
        ("lit_cos", lit_cos, 0 <= lit_cos < 1),
        ("percentile", percentile, 0 <= percentile <= 100),
        ("target_y", target_y, target_y > 0 and math.isfinite(target_y)),
    ):
        if not ok:
            raise ValueError(f"`fidelity({name})` is out of range, got {value!r}.")
    dtype = np.dtype(dtype or jnp.result_type(float))

    lit = _lit_mask(scene, size, dtype, lit_cos)
    n_lit = int(lit.sum())
    if n_lit == 0:
        raise ValueError("`fidelity(scene)` lights no pixel of the sphere.")
    images = {
        "measured": _render("measured", measured, scene, size, dtype),
        "fit": _render("fit", fit, scene, size, dtype),
    }
    for name, img in images.items():
        if not np.all(np.isfinite(img[lit])):
            raise ValueError(f"`fidelity({name})` renders non-finite values in lit pixels.")

    # one exposure for both, from the measured image's luminance over the lit pixels
    k = auto_exposure(images["measured"][lit], percentile, target_y)
    if not k > 0:
        raise ValueError(
            f"`fidelity(measured)` renders black: its {percentile:g}th-percentile luminance "
            f"over the {n_lit} lit pixels is not positive, so no exposure can be set."
        )
    exposed = {name: img * k for name, img in images.items()}
    if clip:
        exposed = {name: np.clip(img, 0.0, 1.0) for name, img in exposed.items()}

    de = np.full((size, size), np.nan)
    de[lit] = delta_e00(exposed["measured"][lit], exposed["fit"][lit])
    vals = de[lit]
    for arr in (de, *exposed.values()):
        arr.setflags(write=False)
    return Fidelity(
        delta_e_mean=float(np.mean(vals)),
        delta_e_p95=float(np.percentile(vals, 95)),
        delta_e_max=float(np.max(vals)),
        exposure=float(k),
        n_lit=n_lit,
        delta_e=de,
        measured_image=exposed["measured"],
        fit_image=exposed["fit"],
        clipped=bool(clip),
    )
