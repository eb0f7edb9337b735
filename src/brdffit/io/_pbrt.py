"""pbrt-v2 / Cornell "irregularly sampled isotropic BRDF" text files (``.brdf``).

Whitespace-separated numbers; ``#`` starts a comment to the end of the line.
Read as one stream (record boundaries do not follow line breaks): ``numWls``,
then ``numWls`` wavelengths in nm, then records of ``4 + numWls`` numbers:
``theta_i phi_i theta_o phi_o`` in **radians**, then the spectral BRDF ``f``
(sr^-1, without the cosine) at those wavelengths.

Spectra are converted to linear sRGB by
:func:`brdffit._materials.reflectance_to_srgb` (colour-science; reflectance
under D65, CIE 1931 2°; a constant spectrum of 1 maps to ``(1, 1, 1)``).
"""

from __future__ import annotations

import logging
import os
import re

import jax
import numpy as np

from .._frame import spherical_to_dir
from .._materials import reflectance_to_srgb
from .._samples import SampleMeta, Samples
from ._errors import FormatError

log = logging.getLogger("brdffit.io")

_TOKEN = re.compile(rb"#[^\n]*|[^\s#]+")
#: Angles up to this much past pi/2 (rounding in the file's six decimals) are accepted.
_HORIZON_SLACK = 1e-6


def _numbers(path, raw: bytes) -> tuple[np.ndarray, np.ndarray]:
    """All numbers of the stream and their byte offsets; comments skipped."""
    toks, offs = [], []
    for m in _TOKEN.finditer(raw):
        tok = m.group()
        if tok[0] != 0x23:  # '#'
            toks.append(tok)
            offs.append(m.start())
    try:
        vals = [float(t) for t in toks]
    except ValueError:
        for t, off in zip(toks, offs):
            try:
                float(t)
            except ValueError:
                shown = t[:40].decode("latin-1")
                raise FormatError(path, f"not a number: {shown!r}", offset=off) from None
        raise  # pragma: no cover - the loop above always finds the culprit
    vals = np.asarray(vals, np.float64)
    offs = np.asarray(offs, np.int64)
    bad = ~np.isfinite(vals)
    if bad.any():
        k = int(np.argmax(bad))
        raise FormatError(path, f"non-finite value {float(vals[k])!r}", offset=int(offs[k]))
    return vals, offs


def spectral_to_rgb(samples: Samples) -> Samples:
    """Spectral samples (channels = wavelengths in nm) converted to linear sRGB.

    Uses :func:`brdffit._materials.reflectance_to_srgb`; ``meta.n_negative``
    counts the samples with a negative channel after the conversion.
    """
    try:
        wls = np.asarray([float(c) for c in samples.channels])
    except (TypeError, ValueError):
        raise ValueError(
            f"`spectral_to_rgb(samples)`: channels must be wavelengths in nm, got "
            f"{tuple(samples.channels)!r}."
        ) from None
    rgb = reflectance_to_srgb(wls, np.asarray(samples.values))
    n_negative = int(np.sum(np.any(rgb < 0, axis=1)))
    out = samples.with_values(jax.device_put(rgb), channels=("r", "g", "b"))
    return out.with_meta(n_negative=n_negative)


def read_pbrt_brdf(path, *, channels: str = "rgb") -> Samples:
    """Read a ``.brdf`` file (module docstring) into :class:`Samples`.

    Args:
        channels: ``"rgb"`` (default): values are linear sRGB, channels
            ``("r", "g", "b")``. ``"spectral"``: values are the spectra, channels
            the wavelengths in nm (floats); :func:`spectral_to_rgb` converts later.

    Negative values (after the colour conversion, out-of-gamut colours give
    them) are kept and counted in ``meta.n_negative``.

    Raises:
        FormatError: naming the file and the byte offset, for a non-number,
            NaN/infinity, a bad ``numWls`` or wavelength list, a count of numbers
            that is not a multiple of ``4 + numWls``, or theta outside ``[0, pi/2]``.
    """
    if channels not in ("rgb", "spectral"):
        raise ValueError(f"`load(channels=...)` must be 'rgb' or 'spectral', got {channels!r}.")
    path = os.fspath(path)
    with open(path, "rb") as fh:
        raw = fh.read()
    vals, offs = _numbers(path, raw)
    if vals.size == 0:
        raise FormatError(path, "no numbers: expected numWls first", offset=len(raw))
    nw = vals[0]
    if nw != np.round(nw) or not 1 <= nw <= 10_000:
        raise FormatError(
            path, f"numWls must be a whole number >= 1, got {nw!r}", offset=int(offs[0])
        )
    nw = int(nw)
    if vals.size < 1 + nw:
        raise FormatError(
            path, f"truncated: numWls = {nw} but only {vals.size - 1} wavelengths", offset=len(raw)
        )
    wls = vals[1 : 1 + nw]
    if np.any(wls <= 0) or np.any(np.diff(wls) <= 0):
        k = 1 + int(np.argmax(np.r_[wls[:1] <= 0, np.diff(wls) <= 0]))
        raise FormatError(
            path, "wavelengths must be positive and increasing (nm)", offset=int(offs[k])
        )
    rec = 4 + nw
    rest = vals.size - 1 - nw
    if rest == 0:
        raise FormatError(path, "no samples after the wavelengths", offset=len(raw))
    if rest % rec:
        full = rest // rec
        k = 1 + nw + full * rec
        raise FormatError(
            path,
            f"{rest} numbers after the wavelengths is not a multiple of 4 + numWls = {rec} "
            f"({full} whole records, {rest - full * rec} numbers left over from here)",
            offset=int(offs[k]),
        )
    data = vals[1 + nw :].reshape(-1, rec)
    theta = data[:, [0, 2]]
    bad = (theta < 0) | (theta > np.pi / 2 + _HORIZON_SLACK)
    if bad.any():
        r, c = np.argwhere(bad)[0]
        k = 1 + nw + r * rec + 2 * c
        raise FormatError(
            path,
            f"theta {float(theta[r, c])!r} rad is outside [0, pi/2] (record {r + 1}; the format "
            "takes radians)",
            offset=int(offs[k]),
        )
    theta = np.minimum(theta, np.pi / 2)
    spectra = data[:, 4:]
    wi = spherical_to_dir(theta[:, 0], data[:, 1])
    wo = spherical_to_dir(theta[:, 1], data[:, 3])
    notes = (("wavelengths_nm", " ".join(repr(float(w)) for w in wls)),)
    if channels == "spectral":
        values, names = spectra, tuple(float(w) for w in wls)
    else:
        values, names = reflectance_to_srgb(wls, spectra), ("r", "g", "b")
    n_negative = int(np.sum(np.any(values < 0, axis=1)))
    if n_negative:
        log.info("%s: kept %d samples with negative values (counted in meta)", path, n_negative)
    meta = SampleMeta(source=path, format="pbrt-brdf", n_negative=n_negative, notes=notes)
    return Samples(wi, wo, jax.device_put(values), channels=names, meta=meta)


__all__ = ["read_pbrt_brdf", "spectral_to_rgb"]
