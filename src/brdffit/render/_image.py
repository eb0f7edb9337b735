"""Image files: linear float32 EXR (OpenEXR), sRGB PNG (colour-science), a comparison sheet.

Images are arrays ``(H, W, C)`` of linear radiance, rows top to bottom, with
``C = 3`` (R, G, B) or ``C = 1`` (grey, written to all three channels). Every
file is written atomically: to a temporary file beside the target, then
``os.replace``.
"""

from __future__ import annotations

import os

import numpy as np

from .._atomic import atomic_path

__all__ = ["write_exr", "read_exr", "to_srgb8", "write_png", "relative_error", "comparison_sheet"]


def _as_rgb(image, api: str) -> np.ndarray:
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


def _atomic(path, suffix: str, write) -> str:
    """Call ``write(tmp_path)``, then move the temporary file onto ``path``."""
    with atomic_path(path, suffix) as tmp:
        write(tmp)
    return os.fspath(path)


def write_exr(path, image) -> str:
    """Write linear float32 channels R, G, B (ZIP-compressed, lossless) to ``path``."""
    import OpenEXR

    img = _as_rgb(image, "write_exr").astype(np.float32)
    channels = {c: np.ascontiguousarray(img[..., k]) for k, c in enumerate("RGB")}
    header = {"compression": OpenEXR.ZIP_COMPRESSION, "type": OpenEXR.scanlineimage}

    def write(tmp):
        with OpenEXR.File(header, channels) as f:
            f.write(tmp)

    return _atomic(path, ".exr", write)


def read_exr(path) -> np.ndarray:
    """Read the R, G, B channels of an EXR file as float32 ``(H, W, 3)``."""
    import OpenEXR

    path = os.fspath(path)
    try:
        with OpenEXR.File(path, separate_channels=True) as f:
            ch = f.channels()
            missing = [c for c in "RGB" if c not in ch]
            if missing:
                raise ValueError(f"{path}: EXR has no channel(s) {missing}; found {sorted(ch)}.")
            return np.stack([np.asarray(ch[c].pixels, np.float32) for c in "RGB"], axis=-1)
    except RuntimeError as err:  # OpenEXR reports unreadable files as RuntimeError
        raise ValueError(f"{path}: not a readable EXR file ({err}).") from None


def to_srgb8(image, exposure: float = 0.0) -> np.ndarray:
    """Linear radiance -> 8-bit sRGB: scale by ``2**exposure`` (EV), clip to [0, 1], encode."""
    import colour

    if not np.isfinite(exposure):
        raise ValueError(f"`exposure` must be finite (EV), got {exposure!r}.")
    img = _as_rgb(image, "to_srgb8").astype(np.float64)
    lin = np.clip(np.nan_to_num(img * 2.0**exposure, nan=0.0), 0.0, 1.0)
    enc = colour.cctf_encoding(lin, function="sRGB")  # IEC 61966-2-1 transfer function
    return np.round(np.asarray(enc) * 255.0).astype(np.uint8)


def write_png(path, image, exposure: float = 0.0) -> str:
    """Write an sRGB-encoded 8-bit PNG of a linear image; ``exposure`` in EV (``x 2**EV``)."""
    from matplotlib.image import imsave

    rgb = to_srgb8(image, exposure)
    return _atomic(path, ".png", lambda tmp: imsave(tmp, rgb, format="png"))


def relative_error(measured, fitted) -> np.ndarray:
    r"""Per-pixel relative error ``|fitted - measured| / |measured|`` (Euclidean over channels).

    NaN where both images are 0 (background); where only ``measured`` is dark the
    denominator is floored at ``1e-3 max|measured|`` so that the map stays finite.
    """
    m = _as_rgb(measured, "relative_error").astype(np.float64)
    f = _as_rgb(fitted, "relative_error").astype(np.float64)
    if m.shape != f.shape:
        raise ValueError(f"images differ in shape: measured {m.shape}, fitted {f.shape}.")
    num = np.linalg.norm(f - m, axis=-1)
    den = np.linalg.norm(m, axis=-1)
    floor = 1e-3 * (np.max(den) if np.max(den) > 0 else 1.0)
    rel = num / np.maximum(den, floor)
    empty = (den == 0) & (np.linalg.norm(f, axis=-1) == 0)
    return np.where(empty, np.nan, rel)


def comparison_sheet(
    path,
    measured,
    fitted,
    *,
    exposure: float = 0.0,
    titles=("measured", "fitted"),
    max_error: float | None = None,
    suptitle: str | None = None,
) -> dict:
    """Draw ``measured | fitted | relative-error heat map`` with a colour bar into one PNG.

    Both images are linear radiance of the same shape; the first two panels are
    sRGB-encoded with ``exposure`` (EV). The heat map is :func:`relative_error`,
    scaled from 0 to ``max_error`` (default: its 99th percentile). Returns
    ``{"path", "rel_rms", "rel_max"}`` over the pixels lit in either image.
    """
    from matplotlib.figure import Figure

    rel = relative_error(measured, fitted)
    lit = np.isfinite(rel)
    vals = rel[lit]
    vmax = (
        max_error
        if max_error is not None
        else (float(np.percentile(vals, 99)) if vals.size else 1.0)
    )
    vmax = max(vmax, 1e-6)
    fig = Figure(figsize=(12, 4.2), dpi=100)
    axes = fig.subplots(1, 3)
    for ax, img, title in zip(axes[:2], (measured, fitted), titles, strict=True):
        ax.imshow(to_srgb8(img, exposure), interpolation="nearest")
        ax.set_title(title)
    im = axes[2].imshow(rel, cmap="inferno", vmin=0.0, vmax=vmax, interpolation="nearest")
    axes[2].set_title("relative error |fit - meas| / |meas|")
    fig.colorbar(im, ax=axes[2], fraction=0.046, pad=0.04)
    for ax in axes:
        ax.set_xticks([])
        ax.set_yticks([])
    if suptitle:
        fig.suptitle(suptitle)
    _atomic(path, ".png", lambda tmp: fig.savefig(tmp, format="png", bbox_inches="tight"))
    rms = float(np.sqrt(np.mean(vals**2))) if vals.size else 0.0
    return {
        "path": os.fspath(path),
        "rel_rms": rms,
        "rel_max": float(vals.max()) if vals.size else 0.0,
    }
