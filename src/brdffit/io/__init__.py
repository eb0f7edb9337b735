"""Readers and writers for reflectance data: CSV, MERL ``.binary``, pbrt ``.brdf``, NPZ,
RGL-EPFL ``.bsdf`` (read only); and the renderer's files: OBJ meshes, EXR and PNG images.

``load(path, **options)`` and ``save(obj, path)`` dispatch on the extension;
every reader raises :class:`FormatError` (naming the file and the line or byte
offset) for a malformed file, and every writer is atomic and takes the object
first, the path second (``write_exr(image, path)``).

Each name loads its module on first use (:mod:`brdffit._lazy`): reading a table does not
import the OBJ reader, and with it the renderer.
"""

import typing

from .. import _lazy

if typing.TYPE_CHECKING:  # what static tools read; at run time these load through __getattr__
    from ._csv import read_csv as read_csv, write_csv as write_csv
    from ._dispatch import load as load, save as save
    from ._errors import FormatError as FormatError
    from ._image import read_exr as read_exr, write_exr as write_exr, write_png as write_png
    from ._merl import (
        load_merl as load_merl,
        read_merl as read_merl,
        save_merl as save_merl,
        write_merl as write_merl,
    )
    from ._npz import read_npz as read_npz, write_npz as write_npz
    from ._obj import load_obj as load_obj
    from ._pbrt import read_pbrt_brdf as read_pbrt_brdf, spectral_to_rgb as spectral_to_rgb
    from ._rgl import RglTable as RglTable, load_rgl as load_rgl, read_rgl as read_rgl
    from ._scene import read_scene as read_scene

__getattr__, __dir__ = _lazy.lazy_names(__name__, _lazy.static_imports(__file__))
