"""Linear radiance images for display: the image shape check and the 8-bit sRGB encoding.

Images are arrays ``(H, W, C)`` of linear radiance, rows top to bottom, with
``C = 3`` (R, G, B) or ``C = 1`` (grey, repeated into all three channels). Both the
file writers (:mod:`brdffit.io`) and the comparison sheet (:mod:`brdffit.render`)
encode through here.
"""

from __future__ import annotations

import numpy as np
from jaxtyping import Shaped, UInt8

__all__ = ["as_rgb", "to_srgb8"]


def as_rgb(image, api: str) -> Shaped[np.ndarray, "h w 3"]:
    """``image`` as a numpy ``(H, W, 3)`` array; ``(H, W)`` and ``(H, W, 1)`` become grey RGB.

    Raises:
        ValueError: any other shape, or an empty image; the message names ``api``.
    """
    img = np.asarray(image)
    if img.ndim == 2:
        img = img[..., None]
    if img.ndim != 3 or img.shape[-1] not in (1, 3) or img.shape[0] == 0 or img.shape[1] == 0:
        raise ValueError(
            f"`{api}(image)` must have shape (H, W, 3), (H, W, 1) or (H, W), got {img.shape}."
        )
    if img.shape[-1] == 1:
        img = np.repeat(img, 3, axis=-1)
    return img


def to_srgb8(image, exposure: float = 0.0) -> UInt8[np.ndarray, "h w 3"]:
    """Linear radiance -> 8-bit sRGB ``(H, W, 3)`` uint8.

    Scales by ``2**exposure`` (EV), clips to ``[0, 1]`` (NaN to 0) and applies the
    IEC 61966-2-1 transfer function (colour-science's ``cctf_encoding``).
    """
    import colour

    if not np.isfinite(exposure):
        raise ValueError(f"`exposure` must be finite (EV), got {exposure!r}.")
    img = as_rgb(image, "to_srgb8").astype(np.float64)
    lin = np.clip(np.nan_to_num(img * 2.0**exposure, nan=0.0), 0.0, 1.0)
    enc = colour.cctf_encoding(lin, function="sRGB")  # IEC 61966-2-1 transfer function
    return np.round(np.asarray(enc) * 255.0).astype(np.uint8)
