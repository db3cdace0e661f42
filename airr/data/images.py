"""Decoding capture files to linear luminance (the manifest's ``encoding``/``black_level``/``scale``).

The file reading and the transfer curves are :mod:`airr.mtf.io`'s; this module adds the
manifest's contract (see :mod:`airr.data.manifest`):

    luminance = scale * linearise((code - black_level) / full)

with ``code`` the raw pixel value, ``full`` = 255 (8-bit), 65535 (16-bit) or 1 (float TIFF),
``linearise`` the identity (``linear``), the inverse sRGB curve (``srgb``, IEC 61966-2-1) or
``v ** gamma`` (``gamma``). Colour files are linearised per channel, then reduced to
luminance with the Rec. 709 weights.
"""
from __future__ import annotations

import os

import numpy as np

from airr.mtf.io import apply_transfer, read_codes, srgb_to_linear, to_luminance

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


def read_raw(path: str | os.PathLike) -> RawImage:
    """Reads an image file's codes with OpenCV (8/16-bit PNG or TIFF, float TIFF).

    Raises:
        ValueError: the file cannot be decoded or has an unsupported pixel type.
    """
    return RawImage(*read_codes(path))


def decode(
    raw: RawImage,
    *,
    encoding: str = "linear",
    gamma: float = 2.2,
    black_level: float = 0.0,
    scale: float = 1.0,
) -> np.ndarray:
    """Linear luminance (float32, (H, W)) from a file's codes; the formula is the module's."""
    if encoding not in ENCODINGS:
        raise ValueError(f"unknown encoding {encoding!r}; allowed: {', '.join(ENCODINGS)}")
    v = (raw.codes.astype(np.float64) - black_level) / (raw.full - black_level)
    v = apply_transfer(v, {"linear": None, "srgb": "srgb", "gamma": float(gamma)}[encoding])
    return np.ascontiguousarray(scale * to_luminance(v), dtype=np.float32)
