r"""A scene described in JSON: camera, image size, exposure, lights, environment and object.

The format (every key optional; the defaults are :func:`brdffit.default_scene`'s)::

    {
      "camera": {"type": "orthographic", "half_width": 1.1,
                 "eye": [0, 0, 10], "target": [0, 0, 0], "up": [0, 1, 0]},
      "image": {"size": 128},
      "exposure": "auto",
      "clip": false,
      "lights": [
        {"type": "directional", "direction": [1, 1, 2], "irradiance": 3.14159},
        {"type": "point", "position": [2, 2, 4], "intensity": [20, 20, 20]},
        {"type": "environment", "path": "sky.exr", "lights": 64, "scale": 1.0,
         "rotation_deg": 0}
      ],
      "object": {"type": "sphere"}
    }

- ``camera.type`` is ``"orthographic"`` (``half_width``) or ``"perspective"``
  (``fov_deg``), with ``eye``, ``target`` and ``up`` (:mod:`brdffit.render._camera`).
- ``exposure``: ``"auto"`` (the reference image's 99th-percentile luminance over the
  lit pixels at ``Y = 0.8``, :func:`brdffit.fidelity`), a positive number (the linear
  factor both images are multiplied by), or ``{"ev": x}`` (``2**x``). ``clip`` clips
  both exposed images to ``[0, 1]`` before the colour difference.
- An ``environment`` is an equirectangular EXR (read by the caller's ``read_image``,
  :func:`brdffit.read_scene` uses OpenEXR), turned into at most ``lights`` directional
  lights (default 64) by :func:`environment_lights`. A relative ``path`` is relative to
  the JSON file. The renderer traces one program per light: compiling a model's render
  took about 0.2 s per light on 2 cores (6 s with 29 lights, 23 s with 112), so a few
  hundred lights cost minutes per candidate.
- ``object``: ``{"type": "sphere"}`` (the unit sphere at the origin, ray-cast exactly) or
  ``{"type": "obj", "path": "model.obj"}`` (Phong-shaded mesh).

Errors name the file and the field, as ``scene.json: lights[1].direction: ...``.
"""

from __future__ import annotations

import dataclasses
import math
import os

import numpy as np

from ._camera import OrthographicCamera, PerspectiveCamera
from ._lights import AmbientLight, DirectionalLight, PointLight
from ._mesh import Mesh
from ._scene import Scene, default_scene

__all__ = ["SceneSpec", "environment_lights", "scene_from_dict", "MAX_ENV_LIGHTS"]

#: The most directional lights an environment map becomes.
MAX_ENV_LIGHTS = 512


@dataclasses.dataclass(frozen=True, eq=False)
class SceneSpec:
    """A scene with what an image comparison needs besides the lights and camera.

    Attributes:
        scene: the :class:`Scene` (camera, lights, ambient).
        size: image side in pixels.
        exposure: the linear factor applied to both images, or ``None`` for auto exposure.
        clip: clip both exposed images to ``[0, 1]``.
        mesh: the object: ``None`` for the unit sphere (ray-cast), else a :class:`Mesh`.
        source: where the description came from (a file name, ``"<default>"``).
        description: a JSON-ready summary (light counts, object, exposure).
    """

    scene: Scene
    size: int = 128
    exposure: float | None = None
    clip: bool = False
    mesh: Mesh | None = None
    source: str = "<default>"
    description: dict = dataclasses.field(default_factory=dict)


def environment_lights(
    image, n: int = 128, *, scale: float = 1.0, rotation_deg: float = 0.0
) -> tuple[DirectionalLight, ...]:
    r"""Directional lights that stand for an equirectangular environment map.

    Pixel ``(row j, column i)`` of an ``H x W`` map is the direction with polar angle
    ``theta = pi (j + 1/2) / H`` from world ``+y`` (up; row 0 is the zenith) and azimuth
    ``phi = 2 pi (i + 1/2) / W - pi + rotation``:
    ``d = (sin theta sin phi, cos theta, sin theta cos phi)``, so the middle column looks
    along ``+z`` (toward the default camera) and the map's edges along ``-z``. It covers
    the solid angle ``(2 pi / W)(pi / H) sin theta``.

    Pixels are drawn with probability ``p_k`` proportional to luminance times solid
    angle, by systematic sampling (``n`` evenly spaced points of the cumulative
    distribution, so the draw is deterministic and well spread). Each draw is a light of
    irradiance ``L_k Omega_k / (n p_k)`` toward ``d_k``: the Monte Carlo estimate of
    :math:`\int L(\omega) f \cos\theta\, d\omega` with that density; pixels drawn more
    than once are merged into one brighter light. The lights' total irradiance equals
    the map's, per channel, for the luminance part, exactly.

    Args:
        image: ``(H, W, 3)`` linear radiance, finite and ``>= 0``.
        n: number of draws (``<=`` :data:`MAX_ENV_LIGHTS`); fewer lights come back
            where draws coincide.
        scale: factor on the radiance.
        rotation_deg: rotation of the map about ``+y``, degrees.
    """
    img = np.asarray(image, np.float64)
    if img.ndim != 3 or img.shape[-1] != 3 or img.shape[0] < 1 or img.shape[1] < 1:
        raise ValueError(f"`environment_lights(image)` must be (H, W, 3), got {img.shape}.")
    if not np.all(np.isfinite(img)) or np.any(img < 0):
        raise ValueError("`environment_lights(image)` must be finite and >= 0.")
    if isinstance(n, bool) or not isinstance(n, int | np.integer) or not 1 <= n <= MAX_ENV_LIGHTS:
        raise ValueError(
            f"`environment_lights(n)` must be an integer in [1, {MAX_ENV_LIGHTS}], got {n!r}."
        )
    h, w, _ = img.shape
    theta = np.pi * (np.arange(h) + 0.5) / h
    phi = 2 * np.pi * (np.arange(w) + 0.5) / w - np.pi + math.radians(rotation_deg)
    omega = (2 * np.pi / w) * (np.pi / h) * np.sin(theta)  # (H,) solid angle per pixel
    lum = img @ np.array([0.2126, 0.7152, 0.0722])  # Rec. 709 / sRGB luminance
    weight = (lum * omega[:, None]).ravel()
    total = weight.sum()
    if not total > 0:
        raise ValueError("`environment_lights(image)` is black: no light to sample.")
    cdf = np.cumsum(weight) / total
    u = (np.arange(n) + 0.5) / n
    picks = np.minimum(np.searchsorted(cdf, u, side="right"), weight.size - 1)
    idx, count = np.unique(picks, return_counts=True)
    rows, cols = np.divmod(idx, w)
    t, p = theta[rows], phi[cols]
    dirs = np.stack([np.sin(t) * np.sin(p), np.cos(t), np.sin(t) * np.cos(p)], axis=-1)
    # irradiance L Omega / (n p) per draw, with p = lum Omega / total
    rad = img.reshape(-1, 3)[idx]
    e = scale * rad * (total / n) / lum.ravel()[idx][:, None] * count[:, None]
    return tuple(DirectionalLight(d, ek) for d, ek in zip(dirs, e, strict=True))


class _Where:
    """The file and field of a value, for error messages."""

    def __init__(self, source: str):
        self.source = source

    def fail(self, field: str, what: str):
        raise ValueError(f"{self.source}: {field}: {what}")


def _keys(where: _Where, field: str, d, allowed) -> dict:
    if not isinstance(d, dict):
        where.fail(field, f"must be an object, got {type(d).__name__}.")
    extra = sorted(set(d) - set(allowed))
    if extra:
        name = f"{field}.{extra[0]}" if field else extra[0]
        where.fail(name, f"unknown field; known: {', '.join(sorted(allowed))}.")
    return d


def _number(where, field, v, lo=-math.inf, *, positive=False) -> float:
    if isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v):
        where.fail(field, f"must be a finite number, got {v!r}.")
    if positive and not v > 0:
        where.fail(field, f"must be > 0, got {v!r}.")
    if v < lo:
        where.fail(field, f"must be >= {lo:g}, got {v!r}.")
    return float(v)


def _vec3(where, field, v) -> list:
    if not isinstance(v, list | tuple) or len(v) != 3:
        where.fail(field, f"must be a list of 3 numbers, got {v!r}.")
    return [_number(where, f"{field}[{k}]", x) for k, x in enumerate(v)]


def _power(where, field, v):
    if isinstance(v, list | tuple):
        if len(v) not in (1, 3):
            where.fail(field, f"must be a number or 3 numbers (R, G, B), got {v!r}.")
        return [_number(where, f"{field}[{k}]", x, 0.0) for k, x in enumerate(v)]
    return _number(where, field, v, 0.0)


def _wrap(where, field, fn, *args, **kwargs):
    """``fn(*args, **kwargs)``, its ValueError reported against ``field``."""
    try:
        return fn(*args, **kwargs)
    except ValueError as err:
        where.fail(field, str(err))


def _camera(where, d):
    d = _keys(where, "camera", d, {"type", "half_width", "fov_deg", "eye", "target", "up"})
    kind = d.get("type", "orthographic")
    kw = {k: _vec3(where, f"camera.{k}", d[k]) for k in ("eye", "target", "up") if k in d}
    if kind == "orthographic":
        if "fov_deg" in d:
            where.fail("camera.fov_deg", "an orthographic camera has half_width, not fov_deg.")
        if "half_width" in d:
            kw["half_width"] = _number(where, "camera.half_width", d["half_width"], positive=True)
        return _wrap(where, "camera", lambda: OrthographicCamera(**kw))
    if kind == "perspective":
        if "half_width" in d:
            where.fail("camera.half_width", "a perspective camera has fov_deg, not half_width.")
        if "fov_deg" in d:
            kw["fov_deg"] = _number(where, "camera.fov_deg", d["fov_deg"], positive=True)
        return _wrap(where, "camera", lambda: PerspectiveCamera(**kw))
    where.fail("camera.type", f"must be 'orthographic' or 'perspective', got {kind!r}.")


def _path(base_dir: str, p) -> str:
    return p if os.path.isabs(p) else os.path.join(base_dir, p)


def _lights(where, items, base_dir, read_image, summary):
    if not isinstance(items, list) or not items:
        where.fail("lights", "must be a non-empty list of lights.")
    out = []
    for k, d in enumerate(items):
        f = f"lights[{k}]"
        if not isinstance(d, dict):
            where.fail(f, f"must be an object, got {type(d).__name__}.")
        kind = d.get("type")
        if kind == "directional":
            _keys(where, f, d, {"type", "direction", "irradiance"})
            direction = _vec3(where, f"{f}.direction", d.get("direction", [1.0, 1.0, 2.0]))
            e = _power(where, f"{f}.irradiance", d.get("irradiance", math.pi))
            out.append(_wrap(where, f"{f}.direction", DirectionalLight, direction, e))
            summary["directional"] += 1
        elif kind == "point":
            _keys(where, f, d, {"type", "position", "intensity"})
            pos = _vec3(where, f"{f}.position", d.get("position", [2.0, 2.0, 4.0]))
            i = _power(where, f"{f}.intensity", d.get("intensity", 1.0))
            out.append(_wrap(where, f"{f}.position", PointLight, pos, i))
            summary["point"] += 1
        elif kind == "environment":
            _keys(where, f, d, {"type", "path", "lights", "scale", "rotation_deg"})
            p = d.get("path")
            if not isinstance(p, str) or not p:
                where.fail(f"{f}.path", "must name an equirectangular EXR file.")
            if not p.lower().endswith(".exr"):
                where.fail(f"{f}.path", f"the environment map must be an EXR file, got {p!r}.")
            n = d.get("lights", 64)
            if isinstance(n, bool) or not isinstance(n, int) or not 1 <= n <= MAX_ENV_LIGHTS:
                where.fail(f"{f}.lights", f"must be an integer in [1, {MAX_ENV_LIGHTS}], got {n}.")
            scale = _number(where, f"{f}.scale", d.get("scale", 1.0), 0.0)
            rot = _number(where, f"{f}.rotation_deg", d.get("rotation_deg", 0.0))
            if read_image is None:
                where.fail(f"{f}.path", "no image reader given (use brdffit.read_scene).")
            try:
                img = read_image(_path(base_dir, p))
            except (ValueError, OSError) as err:
                where.fail(f"{f}.path", str(err))
            env = _wrap(
                where, f"{f}.path", environment_lights, img, n, scale=scale, rotation_deg=rot
            )
            out.extend(env)
            summary["environment"].append({"path": p, "lights": len(env)})
        else:
            kinds = "'directional', 'point' or 'environment'"
            where.fail(f"{f}.type", f"must be {kinds}, got {kind!r}.")
    return tuple(out)


def scene_from_dict(
    d: dict, *, source: str = "<dict>", base_dir: str = ".", read_image=None, read_mesh=None
) -> SceneSpec:
    """The :class:`SceneSpec` of a scene description (the module docstring's format).

    Args:
        d: the parsed JSON object.
        source: the file name, for messages.
        base_dir: the folder relative paths are resolved against.
        read_image: ``path -> (H, W, 3)`` for environment maps (``brdffit.read_exr``).
        read_mesh: ``path -> Mesh`` for ``object.type = "obj"`` (``brdffit.load_obj``).

    Raises:
        ValueError: ``"<source>: <field>: <what is wrong>"``.
    """
    where = _Where(source)
    top = {"camera", "image", "size", "exposure", "clip", "lights", "ambient", "object"}
    d = _keys(where, "", d, top)
    base = default_scene()
    camera = _camera(where, d["camera"]) if "camera" in d else base.camera
    summary = {"directional": 0, "point": 0, "environment": []}
    lights = (
        _lights(where, d["lights"], base_dir, read_image, summary)
        if "lights" in d
        else base.lights
    )
    if "lights" not in d:
        summary["directional"] = 1
    ambient = None
    if "ambient" in d:
        a = _keys(where, "ambient", d["ambient"], {"ia", "ka"})
        ia = _power(where, "ambient.ia", a.get("ia", 0.1))
        ambient = AmbientLight(ia, _power(where, "ambient.ka", a.get("ka", 1.0)))
    size = 128
    if "image" in d:
        img = _keys(where, "image", d["image"], {"size"})
        size = img.get("size", size)
        field = "image.size"
    else:
        size, field = d.get("size", size), "size"
    if isinstance(size, bool) or not isinstance(size, int) or not 8 <= size <= 4096:
        where.fail(field, f"must be an integer in [8, 4096], got {size!r}.")
    exposure = d.get("exposure", "auto")
    if exposure == "auto":
        exposure = None
    elif isinstance(exposure, dict):
        _keys(where, "exposure", exposure, {"ev"})
        exposure = 2.0 ** _number(where, "exposure.ev", exposure.get("ev", 0.0))
    elif isinstance(exposure, int | float) and not isinstance(exposure, bool):
        exposure = _number(where, "exposure", exposure, positive=True)
    else:
        what = "must be 'auto', a positive number or {'ev': x}"
        where.fail("exposure", f"{what}, got {exposure!r}.")
    clip = d.get("clip", False)
    if not isinstance(clip, bool):
        where.fail("clip", f"must be true or false, got {clip!r}.")
    mesh, obj_desc = None, {"type": "sphere"}
    if "object" in d:
        o = _keys(where, "object", d["object"], {"type", "path"})
        kind = o.get("type", "sphere")
        if kind == "obj":
            p = o.get("path")
            if not isinstance(p, str) or not p.lower().endswith(".obj"):
                where.fail("object.path", f"must name an .obj file, got {p!r}.")
            if read_mesh is None:
                where.fail("object.path", "no mesh reader given (use brdffit.read_scene).")
            try:
                mesh = read_mesh(_path(base_dir, p))
            except (ValueError, OSError) as err:
                where.fail("object.path", str(err))
            obj_desc = {"type": "obj", "path": p}
        elif kind == "sphere":
            if "path" in o:
                where.fail("object.path", "a sphere has no path.")
        else:
            where.fail("object.type", f"must be 'sphere' or 'obj', got {kind!r}.")
    scene = _wrap(where, "lights", lambda: Scene(camera=camera, lights=lights, ambient=ambient))
    description = {
        "source": source,
        "camera": type(camera).__name__,
        "size": size,
        "exposure": "auto" if exposure is None else exposure,
        "clip": clip,
        "lights": dict(summary, total=len(lights)),
        "object": obj_desc,
    }
    return SceneSpec(scene, size, exposure, clip, mesh, source, description)
