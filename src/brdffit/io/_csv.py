"""CSV, the documented interchange format for reflectance samples.

Schema (one header row, then one row per sample, comma-separated, UTF-8)::

    theta_i,phi_i,theta_o,phi_o,r,g,b[,weight]      (or ...,phi_o,value[,weight])

- ``theta_*`` and ``phi_*`` are in **degrees** (theta from the normal ``+z``,
  ``0 <= theta <= 90``; phi counter-clockwise from ``+x``, any finite value).
- ``r,g,b`` (three channels) or ``value`` (one channel) are ``f`` in sr^-1,
  without the cosine. Small negative values are real data (noise after
  background subtraction, out-of-gamut colour): they are kept and counted in
  ``meta.n_negative``.
- ``weight`` (optional) is a per-sample weight ``>= 0``.
- Columns are found by name (case-insensitive, in any order); blank lines and
  lines starting with ``#`` are skipped.

The writer emits the columns in the order above. Angles are written with 10
decimals (1e-10 degrees, about 2e-12 rad); values and weights with Python's
shortest round-trip ``repr``, so they reload bit-identical, and a
save -> load -> save cycle is byte-identical (with JAX's float64 mode on; in
float32 the directions themselves only carry about 1e-5 degrees).
"""

from __future__ import annotations

import logging
import os

import jax
import numpy as np

from .._atomic import atomic_open
from .._frame import spherical_to_dir
from .._samples import SampleMeta, Samples
from ._errors import FormatError

log = logging.getLogger("brdffit.io")

ANGLES = ("theta_i", "phi_i", "theta_o", "phi_o")
RGB = ("r", "g", "b")
VALUE = ("value",)
WEIGHT = "weight"
KNOWN = set(ANGLES) | set(RGB) | set(VALUE) | {WEIGHT}

#: The units check (see :func:`looks_like_radians`) needs some evidence of size.
RADIANS_MIN_THETA = 0.1


def _header(path, name_line: str, lineno: int) -> dict[str, int]:
    names = [c.strip().lower() for c in name_line.split(",")]
    seen: dict[str, int] = {}
    for k, name in enumerate(names):
        if not name:
            raise FormatError(path, f"header: column {k + 1} has no name", line=lineno)
        if name not in KNOWN:
            raise FormatError(
                path,
                f"header: unknown column {name!r}; expected {','.join(ANGLES)}, then r,g,b "
                "or value, and optionally weight",
                line=lineno,
            )
        if name in seen:
            raise FormatError(path, f"header: column {name!r} appears twice", line=lineno)
        seen[name] = k
    for name in ANGLES:
        if name not in seen:
            raise FormatError(path, f"header: missing column {name!r}", line=lineno)
    has_rgb = [c for c in RGB if c in seen]
    if has_rgb and "value" in seen:
        raise FormatError(path, "header: give either r,g,b or value, not both", line=lineno)
    if has_rgb and len(has_rgb) != 3:
        missing = [c for c in RGB if c not in seen]
        raise FormatError(path, f"header: missing column {missing[0]!r}", line=lineno)
    if not has_rgb and "value" not in seen:
        raise FormatError(path, "header: missing value columns: r,g,b or value", line=lineno)
    return seen


def looks_like_radians(theta: np.ndarray, phi: np.ndarray) -> bool:
    """Whether "degree" columns hold radians.

    The rule: every theta is at most ``pi/2`` (1.5708) and every ``|phi|`` at
    most ``2 pi`` (6.2832), the largest theta exceeds ``0.1`` (a file of samples
    at the pole proves nothing), and at least one angle is not a whole number
    (degree grids of integers such as 0 and 1 are left alone). In degrees this
    would be a set confined within 1.6° of the normal and 6.3° of azimuth, which
    no gonioreflectometer scan is; in radians it is an ordinary hemisphere.
    """
    if theta.size == 0:
        return False
    fits = np.max(theta) <= np.pi / 2 + 1e-9 and np.max(np.abs(phi)) <= 2 * np.pi + 1e-9
    if not fits or np.max(theta) <= RADIANS_MIN_THETA:
        return False
    every = np.concatenate([theta.ravel(), phi.ravel()])
    return bool(np.any(every != np.round(every)))


def _lines(path, raw: bytes) -> list[str]:
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        line = raw[: exc.start].count(b"\n") + 1
        raise FormatError(path, "not UTF-8 text", line=line, offset=exc.start) from None
    if text.startswith("\ufeff"):
        text = text[1:]
    if "\x00" in text:
        pos = text.index("\x00")
        raise FormatError(path, "NUL character: not a text file", line=text.count("\n", 0, pos) + 1)
    return text.split("\n")


def _parse_row(path, cells: list[str], names: list[str], lineno: int) -> list[float]:
    try:
        row = [float(c) for c in cells]
    except ValueError:
        row = []
        for name, c in zip(names, cells):
            try:
                row.append(float(c))
            except ValueError:
                raise FormatError(
                    path, f"column {name!r}: not a number: {c.strip()[:40]!r}", line=lineno
                ) from None
    return row


def read_csv(path, *, check_units: bool = True) -> Samples:
    """Read the CSV interchange format (module docstring) into :class:`Samples`.

    Args:
        path: the file.
        check_units: reject angle columns that look like radians
            (:func:`looks_like_radians`); pass ``False`` for a genuine data set
            within 1.6° of the normal.

    Raises:
        FormatError: naming the file and the line, for a missing or unknown
            column, a wrong number of cells, a non-numeric cell, NaN or infinity,
            theta outside ``[0, 90]``, a negative weight, radians, or no data.
    """
    path = os.fspath(path)
    with open(path, "rb") as fh:
        raw = fh.read()
    lines = _lines(path, raw)
    header = None
    rows: list[list[float]] = []
    linenos: list[int] = []
    for k, line in enumerate(lines):
        line = line.rstrip("\r")
        stripped = line.strip()
        if not stripped or stripped.startswith("#"):
            continue
        lineno = k + 1
        if header is None:
            header = _header(path, line, lineno)
            names = sorted(header, key=header.get)
            ncol = len(names)
            continue
        cells = line.split(",")
        if len(cells) != ncol:
            raise FormatError(
                path, f"expected {ncol} cells ({','.join(names)}), got {len(cells)}", line=lineno
            )
        rows.append(_parse_row(path, cells, names, lineno))
        linenos.append(lineno)
    if header is None:
        raise FormatError(path, "empty file: no header row", line=1)
    if not rows:
        raise FormatError(path, "no data rows after the header", line=len(lines))
    data = np.asarray(rows, np.float64)
    lineno_of = np.asarray(linenos)

    bad = ~np.isfinite(data)
    if bad.any():
        r, c = np.argwhere(bad)[0]
        raise FormatError(
            path, f"column {names[c]!r}: non-finite value {data[r, c]:g}", line=int(lineno_of[r])
        )
    col = {name: data[:, k] for name, k in header.items()}
    theta = np.stack([col["theta_i"], col["theta_o"]], axis=1)
    phi = np.stack([col["phi_i"], col["phi_o"]], axis=1)
    out_of_range = (theta < 0) | (theta > 90)
    if out_of_range.any():
        r, c = np.argwhere(out_of_range)[0]
        name = ("theta_i", "theta_o")[c]
        raise FormatError(
            path,
            f"column {name!r}: {theta[r, c]:g} degrees is outside [0, 90] (above the horizon)",
            line=int(lineno_of[r]),
        )
    if check_units and looks_like_radians(theta, phi):
        r = int(np.argmax(theta.max(axis=1)))
        raise FormatError(
            path,
            f"the angle columns look like radians (all theta <= pi/2, largest {theta.max():.6g}; "
            "all |phi| <= 2 pi); the CSV format takes degrees: multiply by 180/pi "
            "(or pass check_units=False if these really are degrees)",
            line=int(lineno_of[r]),
        )
    weight = None
    if WEIGHT in col:
        neg = col[WEIGHT] < 0
        if neg.any():
            r = int(np.argmax(neg))
            raise FormatError(
                path, f"column 'weight': negative weight {col[WEIGHT][r]:g}", line=int(lineno_of[r])
            )
        weight = jax.device_put(col[WEIGHT])
    channels = RGB if "r" in col else VALUE
    values = np.stack([col[c] for c in channels], axis=1)
    n_negative = int(np.sum(np.any(values < 0, axis=1)))
    if n_negative:
        log.info("%s: kept %d samples with negative values (counted in meta)", path, n_negative)
    rad = np.deg2rad(np.stack([col[a] for a in ANGLES]))
    # host arrays to the device with device_put: jnp.asarray compiles a staging program
    return Samples(
        spherical_to_dir(rad[0], rad[1]),
        spherical_to_dir(rad[2], rad[3]),
        jax.device_put(values),
        weight,
        channels=channels,
        meta=SampleMeta(source=path, format="csv", n_negative=n_negative),
    )


def _angles_deg(w: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``(theta, phi)`` in degrees, rounded to 10 decimals; phi in ``[0, 360)``, 0 at the pole.

    ``atan2(hypot(x, y), z)`` keeps full relative precision near the pole, where
    ``acos(z)`` loses half the digits.
    """
    x, y, z = (np.asarray(w[:, k], np.float64) for k in range(3))
    rho = np.hypot(x, y)
    theta = np.round(np.degrees(np.arctan2(rho, z)), 10) + 0.0
    phi = np.degrees(np.arctan2(y, x))
    phi = np.where(rho == 0, 0.0, np.where(phi < 0, phi + 360.0, phi))
    phi = np.round(phi, 10)
    phi = np.where(phi >= 360.0, phi - 360.0, phi) + 0.0  # + 0.0 turns -0.0 into 0.0
    return theta, phi


def format_csv(samples: Samples) -> bytes:
    """The CSV text of ``samples`` (module docstring), as UTF-8 bytes."""
    if samples.n_channels == 3 and tuple(samples.channels) == RGB:
        value_names = RGB
    elif samples.n_channels == 1:
        value_names = VALUE
    else:
        raise ValueError(
            f"`save(samples, '.csv')`: CSV holds r,g,b or one value column; these samples have "
            f"channels {tuple(samples.channels)!r}. Save them as .npz instead."
        )
    ti, pi_ = _angles_deg(np.asarray(samples.wi))
    to, po = _angles_deg(np.asarray(samples.wo))
    if np.any(ti > 90) or np.any(to > 90):
        k = int(np.argmax((ti > 90) | (to > 90)))
        raise ValueError(
            f"`save(samples, '.csv')`: sample {k} is below the horizon (theta_i={ti[k]:.6g}°, "
            f"theta_o={to[k]:.6g}°); the CSV format holds 0 <= theta <= 90."
        )
    values = np.asarray(samples.values, np.float64)
    weight = None if samples.weight is None else np.asarray(samples.weight, np.float64)
    if not np.all(np.isfinite(values)) or (weight is not None and not np.all(np.isfinite(weight))):
        raise ValueError("`save(samples, '.csv')`: values and weights must be finite.")
    names = ANGLES + value_names + ((WEIGHT,) if weight is not None else ())
    out = [",".join(names)]
    ang = np.stack([ti, pi_, to, po], axis=1).tolist()
    vals = values.tolist()
    wts = weight.tolist() if weight is not None else None
    rep = float.__repr__
    for k in range(len(ang)):
        cells = [f"{a:.10f}" for a in ang[k]] + [rep(v) for v in vals[k]]
        if wts is not None:
            cells.append(rep(wts[k]))
        out.append(",".join(cells))
    return ("\n".join(out) + "\n").encode("utf-8")


def write_csv(samples: Samples, path) -> None:
    """Write ``samples`` as CSV atomically (temporary file, then ``os.replace``)."""
    data = format_csv(samples)
    with atomic_open(path) as fh:
        fh.write(data)


__all__ = ["read_csv", "write_csv", "format_csv", "looks_like_radians"]
