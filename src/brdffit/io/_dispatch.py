"""``load`` and ``save``: one entry point per direction, dispatching on the file extension."""

from __future__ import annotations

import inspect
import os

from ._csv import read_csv, write_csv
from ._merl import load_merl, save_merl
from ._npz import read_npz, write_npz
from ._pbrt import read_pbrt_brdf
from ._rgl import load_rgl

#: Extension -> reader. Each reader takes the path and keyword-only options.
READERS = {
    ".csv": read_csv,
    ".binary": load_merl,
    ".brdf": read_pbrt_brdf,
    ".npz": read_npz,
    ".bsdf": load_rgl,
}
#: Extension -> writer ``(obj, path)``.
WRITERS = {".csv": write_csv, ".binary": save_merl, ".npz": write_npz}


def _ext(path) -> str:
    return os.path.splitext(os.fspath(path))[1].lower()


def load(path, **options):
    """Read reflectance samples from ``path``; the extension picks the format.

    - ``.csv`` (the interchange format; degrees): option ``check_units=True``.
    - ``.binary`` (MERL): options ``stride=1``, ``n=None``, ``seed=0``,
      ``weights="solid-angle"`` (each cell weighted by the directions it covers), and
      ``table=False`` (``True`` returns a :class:`brdffit.MerlTable`).
    - ``.brdf`` (pbrt/Cornell spectral): option ``channels="rgb"`` or ``"spectral"``.
    - ``.npz`` (lossless cache of :class:`brdffit.Samples`): no options.
    - ``.bsdf`` (RGL-EPFL isotropic RGB tables): options ``n=20000`` direction pairs,
      uniform over the hemisphere pair, ``seed=0``, ``clip=True``, and ``table=False``
      (``True`` returns a :class:`brdffit.RglTable`).

    Returns :class:`brdffit.Samples` (or a ``MerlTable``/``RglTable`` with ``table=True``).

    Raises:
        FormatError: the file is malformed; the message names the file and the
            line or byte offset. Nothing is ever returned partially.
        ValueError: an unknown extension or option.
        OSError: the file cannot be opened.
    """
    ext = _ext(path)
    if ext not in READERS:
        raise ValueError(
            f"`load(path)`: unknown extension {ext!r} in {os.fspath(path)!r}; "
            f"expected one of {', '.join(READERS)}."
        )
    reader = READERS[ext]
    allowed = [p for p in inspect.signature(reader).parameters if p != "path"]
    for key in options:
        if key not in allowed:
            raise ValueError(
                f"`load(..., {key}=...)`: not an option for {ext} files; options: "
                f"{', '.join(allowed) or 'none'}."
            )
    return reader(path, **options)


def save(obj, path) -> None:
    """Write samples or a model to ``path`` atomically (temporary file, then rename).

    - ``.csv``: :class:`brdffit.Samples` with channels ``r, g, b`` or one channel.
    - ``.npz``: any :class:`brdffit.Samples`, losslessly.
    - ``.binary``: a model (evaluated at the MERL cell centres; cells below the
      horizon written as ``-1``), a :class:`brdffit.MerlTable`, or a
      ``(3, 90, 90, 180)`` table in sr^-1.
    """
    ext = _ext(path)
    if ext not in WRITERS:
        raise ValueError(
            f"`save(obj, path)`: cannot write {ext!r} files ({os.fspath(path)!r}); "
            f"expected one of {', '.join(WRITERS)}."
        )
    WRITERS[ext](obj, path)


__all__ = ["load", "save", "READERS", "WRITERS"]
