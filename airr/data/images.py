"""Decoding capture files to linear luminance (the manifest's ``encoding``/``black_level``/``scale``).

A deliberately small reader: the MTF branch has its own (``airr.mtf.io.read_image``); the two
will be merged once both are on main. The contract here is the manifest's (see
:mod:`airr.data.manifest`):

    luminance = scale * linearise((code - black_level) / full)

with ``code`` the raw pixel value, ``full`` = 255 (8-bit), 65535 (16-bit) or 1 (float TIFF),
``linearise`` the identity (``linear``), the inverse sRGB curve (``srgb``, IEC 61966-2-1) or
``v ** gamma`` (``gamma``). Colour files are linearised per channel, then reduced to
luminance with the Rec. 709 weights.
"""
from __future__ import annotations

import os

import cv2
import numpy as np

__all__ = ["ENCODINGS", "RawImage", "decode", "read_raw", "srgb_to_linear"]

#: The transfer functions a manifest may name.
ENCODINGS = ("linear", "srgb", "gamma")


class RawImage:
    """A file's pixel codes as read (no scaling): ``codes`` (H, W[, C]) and its ``full`` code."""

    __slots__ = ("codes", "full", "bits")

    def __init__(self, codes: np.ndarray, full: float, bits: int | None) -> None:
        self.codes = codes
        self.full = full
        self.bits = bits  #: 8 or 16 for integer files, None for float TIFFs


def srgb_to_linear(v: np.ndarray) -> np.ndarray:
    """Inverse sRGB transfer of values in [0, 1] (IEC 61966-2-1)."""
    v = np.asarray(v, dtype=np.float64)
    return np.where(v <= 0.04045, v / 12.92, ((v + 0.055) / 1.055) ** 2.4)


def read_raw(path: str | os.PathLike) -> RawImage:
    """Reads an image file's codes with OpenCV (8/16-bit PNG or TIFF, float TIFF).

    Raises:
        ValueError: the file cannot be decoded or has an unsupported pixel type.
    """
    p = os.fspath(path)
    raw = cv2.imread(p, cv2.IMREAD_UNCHANGED)
    if raw is None or raw.size == 0:
        raise ValueError("cannot be decoded as an image")
    if raw.dtype == np.uint8:
        full, bits = 255.0, 8
    elif raw.dtype == np.uint16:
        full, bits = 65535.0, 16
    elif raw.dtype in (np.float32, np.float64):
        full, bits = 1.0, None
    else:
        raise ValueError(f"has unsupported pixel type {raw.dtype}; use 8/16-bit or float images")
    if raw.ndim == 3:
        if raw.shape[2] == 4:  # drop alpha
            raw = raw[:, :, :3]
        if raw.shape[2] == 1:
            raw = raw[:, :, 0]
    return RawImage(raw, full, bits)


def decode(
    raw: RawImage,
    *,
    encoding: str = "linear",
    gamma: float = 2.2,
    black_level: float = 0.0,
    scale: float = 1.0,
) -> np.ndarray:
    """Linear luminance (float32, (H, W)) from a file's codes; the formula is the module's."""
    v = (raw.codes.astype(np.float64) - black_level) / (raw.full - black_level)
    if encoding == "srgb":
        v = srgb_to_linear(np.clip(v, 0.0, 1.0))
    elif encoding == "gamma":
        v = np.clip(v, 0.0, None) ** float(gamma)
    elif encoding != "linear":
        raise ValueError(f"unknown encoding {encoding!r}; allowed: {', '.join(ENCODINGS)}")
    if v.ndim == 3:  # OpenCV's channel order is BGR
        v = 0.0722 * v[:, :, 0] + 0.7152 * v[:, :, 1] + 0.2126 * v[:, :, 2]
    return np.ascontiguousarray(scale * v, dtype=np.float32)
