"""How far apart two MTF curves are over a band: :func:`mtf_difference`.

Every comparison of MTF curves in the project (the reduced model against the renderer, a
model setting against its reference, an ablated term against the full model) asks the same
question: the largest (or RMS) absolute difference of two curves over ``0 <= f <= f_max``.
The curves come from different estimators or ROIs, so their frequency grids need not agree.

Convention: the difference is taken on the **reference's** grid points in ``[0, f_max]``
plus ``f_max`` itself (the band's end need not be a grid point), the other curve (and the
reference at ``f_max``) linearly interpolated. Both curves must reach ``f_max``: nothing is
extrapolated. NumPy, not differentiable (losses that need gradients live in
:mod:`airr.fit.losses`).
"""
from __future__ import annotations

import math
from typing import Any, Union

import numpy as np

from airr.mtf._common import check_positive_number

__all__ = ["MTF_DIFFERENCE_METRICS", "mtf_difference"]

_API = "airr.mtf.mtf_difference()"

#: ``max``: max |MTF - MTF_ref| on the band's points; ``rms``: the root of the mean of the
#: squared difference over the band (trapezoidal rule in f, so independent of the spacing).
MTF_DIFFERENCE_METRICS = ("max", "rms")

#: An MTF curve: an :class:`~airr.mtf.MTFResult` or :class:`~airr.mtf.SurrogateMTF` (any
#: object with ``frequencies`` and ``mtf``), or a pair ``(frequencies, mtf)`` of (K,) arrays.
Curve = Union[Any, tuple]


def _to_numpy(x: Any) -> np.ndarray:
    if hasattr(x, "detach"):  # torch tensors, without importing torch
        x = x.detach().cpu().numpy()
    return np.asarray(x, dtype=np.float64)


def _curve(name: str, curve: Curve) -> tuple[np.ndarray, np.ndarray]:
    """``(frequencies, mtf)`` as float64 (K,) arrays, checked: finite, increasing grid."""
    if hasattr(curve, "frequencies") and hasattr(curve, "mtf"):
        f, m = curve.frequencies, curve.mtf
    elif isinstance(curve, (tuple, list)) and len(curve) == 2:
        f, m = curve
    else:
        raise TypeError(
            f"{_API}: {name} must be an MTFResult, a SurrogateMTF or a pair (frequencies, mtf); "
            f"got {type(curve).__name__}."
        )
    f, m = _to_numpy(f), _to_numpy(m)
    if f.ndim != 1 or m.shape != f.shape:
        raise ValueError(
            f"{_API}: {name} must have 1-D frequencies and an MTF of the same shape; got "
            f"{tuple(f.shape)} and {tuple(m.shape)} (batches: compare one curve at a time)."
        )
    if f.size < 2:
        raise ValueError(f"{_API}: {name} has {f.size} frequency; at least 2 are needed.")
    if not (np.isfinite(f).all() and np.isfinite(m).all()):
        raise ValueError(f"{_API}: {name} has NaN or Inf values; frequencies and MTF must be finite.")
    if not (np.diff(f) > 0).all():
        raise ValueError(f"{_API}: {name}'s frequencies must be strictly increasing.")
    return f, m


def mtf_difference(curve: Curve, reference: Curve, f_max: float = 1.0, metric: str = "max") -> float:
    """Absolute difference of two MTF curves over ``0 <= f <= f_max`` (module docstring).

    Args:
        curve: the MTF to judge: an :class:`~airr.mtf.MTFResult`, a
            :class:`~airr.mtf.SurrogateMTF` (single image, (K,)) or ``(frequencies, mtf)``,
            (K,) arrays or tensors, frequencies strictly increasing.
        reference: the curve it is compared with, same forms; its grid is the one used.
        f_max: the band's upper end, in the curves' frequency unit (lp/mm for pitches in mm;
            1.0 is the paper's band). Both curves must reach it.
        metric: ``max`` (largest |difference| on the band's points) or ``rms`` (square root
            of the band average of the squared difference, trapezoidal in f).

    Returns:
        The difference, >= 0 (MTF units).

    Raises:
        TypeError: a curve of another type.
        ValueError: an unknown metric, a bad ``f_max``, curves that are not 1-D, finite and
            increasing, or that do not reach ``f_max`` (or start above 0).
    """
    if metric not in MTF_DIFFERENCE_METRICS:
        raise ValueError(f"{_API}: metric={metric!r} is unknown; allowed: {', '.join(MTF_DIFFERENCE_METRICS)}.")
    f_max = check_positive_number(_API, "f_max", f_max)
    f, m = _curve("curve", curve)
    fr, mr = _curve("reference", reference)
    for name, g in (("curve", f), ("reference", fr)):
        if g[-1] < f_max * (1 - 1e-12):
            raise ValueError(
                f"{_API}: f_max={f_max!r} lies beyond the {name}'s frequency range "
                f"(it ends at {g[-1]:.6g}); lower f_max or extend the curve."
            )
        if g[0] > 0:
            raise ValueError(
                f"{_API}: the {name} starts at f = {g[0]:.6g}; the band 0..f_max must be covered "
                "(no extrapolation)."
            )
    inside = (fr >= 0) & (fr < f_max)
    grid = np.concatenate([fr[inside], [f_max]])
    ref = np.concatenate([mr[inside], [np.interp(f_max, fr, mr)]])
    diff = np.abs(np.interp(grid, f, m) - ref)
    if metric == "max":
        return float(diff.max())
    sq = diff * diff
    return float(math.sqrt(np.sum(0.5 * (sq[1:] + sq[:-1]) * np.diff(grid)) / (grid[-1] - grid[0])))
