"""``load`` and ``save``: one entry point per direction, dispatching on the file extension."""

from __future__ import annotations

import importlib
import inspect
import os

#: Extension -> reader, as (module, function): a format's module is imported when a file
#: of it is read. Each reader takes the path and keyword-only options.
READERS = {
    ".csv": ("._csv", "read_csv"),
    ".binary": ("._merl", "load_merl"),
    ".brdf": ("._pbrt", "read_pbrt_brdf"),
    ".npz": ("._npz", "read_npz"),
    ".bsdf": ("._rgl", "load_rgl"),
}
#: Extension -> writer ``(obj, path)``, as (module, function).
WRITERS = {
    ".csv": ("._csv", "write_csv"),
    ".binary": ("._merl", "save_merl"),
    ".npz": ("._npz", "write_npz"),
}


def _function(entry: tuple[str, str]):
    module, name = entry
    return getattr(importlib.import_module(module, __package__), name)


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
    reader = _function(READERS[ext])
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
    _function(WRITERS[ext])(obj, path)


__all__ = ["load", "save", "READERS", "WRITERS"]
