"""Reading captures for the MTF: 16-bit PNG/TIFF and 8-bit images, with linearisation.

The e-SFR assumes intensities proportional to light. Raw 16-bit captures (PNG or TIFF from a
camera's linear pipeline) are linear already: read them with ``linearize=None``. 8-bit JPEG
or PNG files from a camera or a screen are normally sRGB-encoded: ``linearize="srgb"``
applies the inverse sRGB transfer (IEC 61966-2-1); ``linearize=2.2`` (any positive number)
applies a pure power law ``v ** gamma``. Colour images are linearised per channel, then
reduced to luminance with the Rec. 709 weights (0.2126 R + 0.7152 G + 0.0722 B).
"""
from __future__ import annotations

import os

import cv2
import numpy as np

__all__ = ["read_image", "srgb_to_linear"]

_API = "airr.read_image()"


def srgb_to_linear(v: np.ndarray) -> np.ndarray:
    """Inverse sRGB transfer of values in [0, 1] (IEC 61966-2-1)."""
    v = np.asarray(v, dtype=np.float64)
    return np.where(v <= 0.04045, v / 12.92, ((v + 0.055) / 1.055) ** 2.4)


def read_image(
    path: str | os.PathLike,
    *,
    linearize: str | float | None = None,
    normalize: bool = True,
) -> np.ndarray:
    """Read a capture as a 2-D float64 array of (linear) intensities.

    Args:
        path: an image file OpenCV reads (PNG and TIFF at 8 or 16 bits, JPEG, ...).
        linearize: None (the file is linear), ``"srgb"`` (inverse sRGB curve) or a positive
            number ``gamma`` (``v ** gamma``). Applied to values normalised to [0, 1].
        normalize: True to scale integer codes to [0, 1] (by 255 or 65535); False keeps the
            codes (only allowed with ``linearize=None``).

    Returns:
        ``(H, W)`` float64 intensities.

    Raises:
        ValueError: for a file that is missing or unreadable, an unsupported bit depth, or an
            unknown ``linearize``.
    """
    p = os.fspath(path)
    if not os.path.isfile(p):
        raise ValueError(f"{_API}: no such file {p!r}.")
    if linearize is not None and linearize != "srgb":
        if isinstance(linearize, str) or not (isinstance(linearize, (int, float)) and linearize > 0):
            raise ValueError(f"{_API}: linearize must be None, 'srgb' or a positive gamma; got {linearize!r}.")
    if linearize is not None and not normalize:
        raise ValueError(f"{_API}: linearize={linearize!r} needs normalize=True (it works on [0, 1] values).")
    raw = cv2.imread(p, cv2.IMREAD_UNCHANGED | cv2.IMREAD_ANYDEPTH | cv2.IMREAD_ANYCOLOR)
    if raw is None:
        raise ValueError(f"{_API}: OpenCV cannot read {p!r} as an image.")
    if raw.dtype == np.uint8:
        scale = 255.0
    elif raw.dtype == np.uint16:
        scale = 65535.0
    elif raw.dtype in (np.float32, np.float64):
        scale = 1.0
    else:
        raise ValueError(f"{_API}: unsupported pixel type {raw.dtype} in {p!r}; use 8/16-bit or float images.")
    img = raw.astype(np.float64)
    if normalize:
        img = img / scale
    if img.ndim == 3:
        if img.shape[2] == 4:  # drop alpha
            img = img[:, :, :3]
        if img.shape[2] == 1:
            img = img[:, :, 0]
    if linearize == "srgb":
        img = srgb_to_linear(img)
    elif linearize is not None:
        img = np.clip(img, 0.0, None) ** float(linearize)
    if img.ndim == 3:  # OpenCV order is BGR
        img = 0.0722 * img[:, :, 0] + 0.7152 * img[:, :, 1] + 0.2126 * img[:, :, 2]
    return np.ascontiguousarray(img)
