"""Sample statistics every layer may use (imports NumPy only): :func:`standard_error`.

The standard error of a mean is written here once: the sample standard deviation with
Bessel's correction (``ddof=1``) over the square root of the number of samples. It is the
spread of a mean of independent draws (seeds of a render, sides of a chart square, repeated
captures); a quantity with fewer than two draws has no measured spread, which is NaN, not 0.
"""
from __future__ import annotations

import math
from typing import Any

import numpy as np

__all__ = ["standard_error"]


def standard_error(values: Any, axis: int | None = None) -> Any:
    """Standard error of the mean: ``std(values, ddof=1) / sqrt(n)``, NaN where ``n < 2``.

    Args:
        values: samples (anything ``np.asarray`` takes); NumPy float64 is used.
        axis: the axis the samples run along; ``None``: all values are one sample set.

    Returns:
        A float for ``axis=None``; otherwise an array of ``values``' shape without ``axis``
        (all NaN where that axis has fewer than 2 entries).
    """
    v = np.asarray(values, dtype=np.float64)
    n = v.size if axis is None else v.shape[axis]
    if n < 2:
        return math.nan if axis is None else np.full(np.delete(np.array(v.shape), axis), math.nan)
    se = v.std(axis=axis, ddof=1) / math.sqrt(n)
    return float(se) if axis is None else se
