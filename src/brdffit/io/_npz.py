"""NPZ: a lossless cache of any :class:`Samples`.

Members: ``wi``, ``wo`` ``(N, 3)``, ``values`` ``(N, C)``, optionally ``weight``
``(N,)``, each in its own dtype, and ``header``: a JSON string holding
``format_version``, ``channels`` (strings or wavelengths) and every
:class:`SampleMeta` field. Loading gives back equal arrays (bit for bit), the
same channels and the same meta. No pickles: the file is read with
``allow_pickle=False``.
"""

from __future__ import annotations

import dataclasses
import io
import json
import os

import jax
import numpy as np

from .._atomic import atomic_open
from .._samples import SampleMeta, Samples
from ._errors import FormatError

FORMAT_VERSION = 1
_ARRAYS = ("wi", "wo", "values", "weight")


def write_npz(samples: Samples, path) -> None:
    """Write ``samples`` losslessly as ``.npz`` (uncompressed), atomically."""
    if not isinstance(samples, Samples):
        raise ValueError(f"`save(obj, '.npz')` takes Samples, got {type(samples).__name__}.")
    meta = dataclasses.asdict(samples.meta)
    meta["notes"] = [list(p) for p in samples.meta.notes]
    header = {"format_version": FORMAT_VERSION, "channels": list(samples.channels), "meta": meta}
    arrays = {"wi": samples.wi, "wo": samples.wo, "values": samples.values}
    if samples.weight is not None:
        arrays["weight"] = samples.weight
    arrays = {k: np.asarray(v) for k, v in arrays.items()}
    arrays["header"] = np.asarray(json.dumps(header))
    buf = io.BytesIO()
    np.savez(buf, **arrays)
    with atomic_open(path) as fh:
        fh.write(buf.getvalue())


def _channel(c):
    if isinstance(c, str) or (isinstance(c, int | float) and not isinstance(c, bool)):
        return c
    raise TypeError(f"channel {c!r} is neither a name nor a wavelength")


def _meta(d) -> SampleMeta:
    if not isinstance(d, dict) or set(d) != {f.name for f in dataclasses.fields(SampleMeta)}:
        raise TypeError("meta must hold exactly the SampleMeta fields")
    for k in ("source", "format", "units"):
        if not isinstance(d[k], str):
            raise TypeError(f"meta.{k} must be a string")
    for k in ("n_dropped", "n_negative"):
        if not isinstance(d[k], int) or isinstance(d[k], bool):
            raise TypeError(f"meta.{k} must be an integer")
    notes = d["notes"]
    if not isinstance(notes, list) or not all(
        isinstance(p, list) and len(p) == 2 and all(isinstance(s, str) for s in p) for p in notes
    ):
        raise TypeError("meta.notes must be a list of [key, value] strings")
    return SampleMeta(**{**d, "notes": tuple(tuple(p) for p in notes)})


def read_npz(path) -> Samples:
    """Read a ``.npz`` written by :func:`write_npz`.

    Raises:
        FormatError: naming the file and the byte offset (0 for an unreadable
            archive, else the offset of the bad member's zip header).
    """
    path = os.fspath(path)
    with open(path, "rb") as fh:
        blob = io.BytesIO(fh.read())  # np.load leaks its own handle when an archive is corrupt
    try:
        npz = np.load(blob, allow_pickle=False)
    except Exception as exc:  # numpy/zipfile raise many types for corrupt archives
        raise FormatError(path, f"not a valid .npz archive ({exc})", offset=0) from None
    if not isinstance(npz, np.lib.npyio.NpzFile):
        raise FormatError(path, "a single .npy array, not a Samples .npz archive", offset=0)
    with npz:
        names = set(npz.files)
        for need in ("wi", "wo", "values", "header"):
            if need not in names:
                raise FormatError(path, f"missing member {need!r}", offset=0)
        extra = names - set(_ARRAYS) - {"header"}
        if extra:
            raise FormatError(path, f"unexpected member {sorted(extra)[0]!r}", offset=0)
        arrays = {}
        for name in sorted(names):
            try:
                where = npz.zip.getinfo(name + ".npy").header_offset
            except (KeyError, AttributeError):
                where = 0
            try:
                arr = npz[name]
            except Exception as exc:  # zlib, CRC, header and truncation errors alike
                raise FormatError(
                    path, f"member {name!r} is unreadable ({exc})", offset=where
                ) from None
            if name == "header":
                try:
                    head = json.loads(str(arr[()])) if arr.dtype.kind == "U" else None
                    if not isinstance(head, dict) or head.get("format_version") != FORMAT_VERSION:
                        raise TypeError(f"format_version must be {FORMAT_VERSION}")
                    if set(head) != {"format_version", "channels", "meta"}:
                        raise TypeError("keys must be format_version, channels, meta")
                    if not isinstance(head["channels"], list):
                        raise TypeError("channels must be a list")
                    channels = tuple(_channel(c) for c in head["channels"])
                    meta = _meta(head["meta"])
                except (TypeError, ValueError, IndexError) as exc:
                    raise FormatError(path, f"bad header member ({exc})", offset=where) from None
                continue
            if arr.dtype.kind != "f":
                raise FormatError(
                    path, f"member {name!r} must be floating point, got {arr.dtype}", offset=where
                )
            if arr.ndim != (1 if name == "weight" else 2):
                raise FormatError(path, f"member {name!r} has shape {arr.shape}", offset=where)
            if not np.all(np.isfinite(arr)):
                raise FormatError(path, f"member {name!r} holds NaN or infinity", offset=where)
            arrays[name] = arr
    try:
        # put on the device (jnp.asarray compiles a staging program per shape)
        return Samples(
            jax.device_put(arrays["wi"]),
            jax.device_put(arrays["wo"]),
            jax.device_put(arrays["values"]),
            None if "weight" not in arrays else jax.device_put(arrays["weight"]),
            channels=channels,
            meta=meta,
        )
    except ValueError as exc:
        raise FormatError(path, f"inconsistent members ({exc})", offset=0) from None


__all__ = ["read_npz", "write_npz"]
