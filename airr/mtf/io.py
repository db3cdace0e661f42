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

__all__ = ["apply_transfer", "read_codes", "read_image", "srgb_to_linear", "to_luminance"]

_API = "airr.read_image()"


def srgb_to_linear(v: np.ndarray) -> np.ndarray:
    """Inverse sRGB transfer of values in [0, 1] (IEC 61966-2-1)."""
    v = np.asarray(v, dtype=np.float64)
    return np.where(v <= 0.04045, v / 12.92, ((v + 0.055) / 1.055) ** 2.4)


class UndecodableImage(ValueError):
    """OpenCV cannot decode the file at all (as opposed to an unsupported pixel type)."""


def read_codes(path: str | os.PathLike) -> tuple[np.ndarray, float, int | None]:
    """A file's pixel codes as OpenCV reads them, colour kept, alpha dropped.

    Returns:
        (codes (H, W) or (H, W, 3) in OpenCV's BGR order, the full-scale code (255, 65535
        or 1 for float files), the bit depth (8, 16, or None for float files)).

    Raises:
        ValueError: the file cannot be decoded, or its pixel type is not 8/16-bit or float
            (the message is a phrase about the file, for callers to prefix with their name).
    """
    raw = cv2.imread(os.fspath(path), cv2.IMREAD_UNCHANGED | cv2.IMREAD_ANYDEPTH | cv2.IMREAD_ANYCOLOR)
    if raw is None or raw.size == 0:
        raise UndecodableImage("cannot be decoded as an image")
    depths = {np.dtype(np.uint8): (255.0, 8), np.dtype(np.uint16): (65535.0, 16)}
    if raw.dtype in depths:
        full, bits = depths[raw.dtype]
    elif raw.dtype in (np.float32, np.float64):
        full, bits = 1.0, None
    else:
        raise ValueError(f"has unsupported pixel type {raw.dtype}; use 8/16-bit or float images")
    if raw.ndim == 3:
        if raw.shape[2] == 4:  # drop alpha
            raw = raw[:, :, :3]
        if raw.shape[2] == 1:
            raw = raw[:, :, 0]
    return raw, full, bits


def apply_transfer(v: np.ndarray, linearize: str | float | None) -> np.ndarray:
    """Linear values from normalised codes: None (already linear), "srgb", or a gamma."""
    if linearize == "srgb":
        return srgb_to_linear(np.clip(v, 0.0, 1.0))
    if linearize is not None:
        return np.clip(v, 0.0, None) ** float(linearize)
    return v


def to_luminance(v: np.ndarray) -> np.ndarray:
    """(H, W) luminance from (H, W) or BGR (H, W, 3) linear values (Rec. 709 weights)."""
    if v.ndim == 3:
        return 0.0722 * v[:, :, 0] + 0.7152 * v[:, :, 1] + 0.2126 * v[:, :, 2]
    return v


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
    try:
        codes, full, _ = read_codes(p)
    except UndecodableImage:
        raise ValueError(f"{_API}: OpenCV cannot read {p!r} as an image.") from None
    except ValueError as exc:
        raise ValueError(f"{_API}: {p!r} {exc}.") from None
    img = codes.astype(np.float64)
    if normalize:
        img = img / full
    return np.ascontiguousarray(to_luminance(apply_transfer(img, linearize)))
