"""Image files: linear float32 EXR (OpenEXR) and sRGB PNG.

Images are arrays ``(H, W, C)`` of linear radiance, rows top to bottom, with
``C = 3`` (R, G, B) or ``C = 1`` (grey, written to all three channels). Every
file is written atomically: to a temporary file beside the target, then
``os.replace``. The writers take the image first and the path second, like
:func:`brdffit.save`.
"""

from __future__ import annotations

import os

import numpy as np
from jaxtyping import Float32

from .._atomic import atomic_path
from .._srgb import as_rgb, to_srgb8
from ._errors import FormatError

__all__ = ["write_exr", "read_exr", "write_png"]


def write_exr(image, path) -> str:
    """Write linear float32 channels R, G, B (ZIP-compressed, lossless) to ``path``.

    Returns the path written, as a string.
    """
    import OpenEXR

    img = as_rgb(image, "write_exr").astype(np.float32)
    channels = {c: np.ascontiguousarray(img[..., k]) for k, c in enumerate("RGB")}
    header = {"compression": OpenEXR.ZIP_COMPRESSION, "type": OpenEXR.scanlineimage}
    with atomic_path(path, ".exr") as tmp:
        with OpenEXR.File(header, channels) as f:
            f.write(tmp)
    return os.fspath(path)


def read_exr(path) -> Float32[np.ndarray, "h w 3"]:
    """Read the R, G, B channels of an EXR file as float32 ``(H, W, 3)``.

    Raises:
        FormatError: the file is not a readable EXR, or lacks one of R, G, B.
        OSError: the file cannot be opened.
    """
    import OpenEXR

    path = os.fspath(path)
    if not os.path.isfile(path):  # OpenEXR reports a missing file as RuntimeError too
        raise FileNotFoundError(f"{path}: no such file.")
    try:
        with OpenEXR.File(path, separate_channels=True) as f:
            ch = f.channels()
            missing = [c for c in "RGB" if c not in ch]
            if missing:
                raise FormatError(path, f"EXR has no channel(s) {missing}; found {sorted(ch)}.")
            return np.stack([np.asarray(ch[c].pixels, np.float32) for c in "RGB"], axis=-1)
    except RuntimeError as err:  # OpenEXR reports unreadable files as RuntimeError
        raise FormatError(path, f"not a readable EXR file ({err}).") from None


def write_png(image, path, exposure: float = 0.0) -> str:
    """Write an sRGB-encoded 8-bit PNG of a linear image; ``exposure`` in EV (``x 2**EV``).

    The encoding is :func:`brdffit.render.to_srgb8`. Returns the path written.
    """
    from matplotlib.image import imsave

    rgb = to_srgb8(image, exposure)
    with atomic_path(path, ".png") as tmp:
        imsave(tmp, rgb, format="png")
    return os.fspath(path)
