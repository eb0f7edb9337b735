"""``read_scene``: a scene JSON file (:mod:`brdffit.render._scene_file`'s format) with its
environment maps read by OpenEXR and its OBJ object by :func:`load_obj`."""

from __future__ import annotations

import json
import os

from ..render import SceneSpec, scene_from_dict
from ._image import read_exr
from ._obj import load_obj

__all__ = ["read_scene"]


def read_scene(path) -> SceneSpec:
    """The :class:`brdffit.render.SceneSpec` of the scene JSON file ``path``.

    Relative paths inside (environment maps, OBJ files) are relative to the file's folder.

    Raises:
        ValueError: ``"<path>: <field>: <what>"`` for a bad field, an environment map that
            is not an EXR, or a file that is not JSON.
        OSError: the file cannot be opened.
    """
    path = os.fspath(path)
    with open(path, encoding="utf-8") as fh:
        text = fh.read()
    try:
        d = json.loads(text)
    except json.JSONDecodeError as err:
        raise ValueError(f"{path}: not JSON (line {err.lineno}: {err.msg}).") from None
    return scene_from_dict(
        d,
        source=path,
        base_dir=os.path.dirname(os.path.abspath(path)),
        read_image=read_exr,
        read_mesh=load_obj,
    )
