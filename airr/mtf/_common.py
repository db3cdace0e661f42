"""Shared helpers of the MTF estimators: input checks and the exact spectral corrections."""
from __future__ import annotations

import math
from typing import Any

import numpy as np

MIN_ROI_PX = 16

# ---------------------------------------------------------------------------------------------
# Input checks (messages start with the API name, quote the bad value, say what is allowed)
# ---------------------------------------------------------------------------------------------


def check_positive_number(api: str, name: str, value: Any) -> float:
    """``value`` as a float, refusing non-numbers, NaN, infinities and values <= 0."""
    try:
        x = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{api}: {name} must be a positive number; got {value!r}.") from None
    if not (math.isfinite(x) and x > 0):
        raise ValueError(f"{api}: {name} must be a positive finite number; got {value!r}.")
    return x


def check_pixel_pitch(api: str, pixel_pitch: float) -> float:
    return check_positive_number(api, "pixel_pitch", pixel_pitch)


def check_oversampling(api: str, oversampling: int) -> int:
    if isinstance(oversampling, bool) or int(oversampling) != oversampling or not 1 <= oversampling <= 16:
        raise ValueError(f"{api}: oversampling must be an integer from 1 to 16; got {oversampling!r}.")
    return int(oversampling)


def check_roi_array(api: str, image: np.ndarray) -> np.ndarray:
    """A finite, non-constant 2-D float64 copy of ``image`` of at least 16 x 16 pixels."""
    arr = np.asarray(image)
    if arr.dtype == object or not (np.issubdtype(arr.dtype, np.number) or arr.dtype == bool):
        raise ValueError(f"{api}: image must be a numeric array; got dtype {arr.dtype}.")
    if arr.ndim != 2:
        raise ValueError(f"{api}: image must be a 2-D array (H, W); got shape {tuple(arr.shape)}.")
    check_roi_shape(api, arr.shape)
    arr = arr.astype(np.float64, copy=False)
    bad = ~np.isfinite(arr)
    if bad.any():
        raise ValueError(
            f"{api}: image contains {int(np.isnan(arr).sum())} NaN and "
            f"{int(np.isinf(arr).sum())} Inf values; all pixels must be finite."
        )
    if arr.max() == arr.min():
        raise ValueError(f"{api}: image is constant (every pixel = {arr.flat[0]!r}); it has no edge.")
    return arr


def check_roi_shape(api: str, shape: tuple[int, ...]) -> None:
    if min(shape[-2:]) < MIN_ROI_PX:
        raise ValueError(
            f"{api}: ROI of {shape[-2]} x {shape[-1]} px is too small; "
            f"both sides must be at least {MIN_ROI_PX} px."
        )


# ---------------------------------------------------------------------------------------------
# Exact corrections of the oversampled e-SFR
# ---------------------------------------------------------------------------------------------


def spectral_correction(f_px: np.ndarray, bin_px: float, box_px: float | None = None) -> np.ndarray:
    """Transfer of the central difference and of the bin averaging at ``f_px`` (cycles/px).

    The LSF is ``(E[n+1] - E[n-1]) / 2`` on bins of width ``bin_px``: its transfer relative to
    the exact derivative is ``sin(2 pi f bin) / (2 pi f bin) = sinc(2 f bin)``. Averaging the
    samples that fall in a bin convolves the ESF with their offset distribution: a box of
    width ``bin_px`` (``sinc(f bin)``) when the phases are evenly spread, else the box of
    equal second moment, width ``box_px``. The measured spectrum is divided by the product.
    """
    box = bin_px if box_px is None else box_px
    return np.sinc(2.0 * f_px * bin_px) * np.sinc(f_px * box)
