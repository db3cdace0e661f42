"""The band of an MTF curve and its mean: :func:`band_frequencies`, :func:`band_mask`, :func:`mean_mtf`.

The band rule is written here once. A curve is sampled on an increasing grid ``f_0 < f_1 <
... < f_{K-1}`` (``f_0 = 0`` for every estimator's default grid, where the MTF is 1). The band
up to ``f_max`` is

* for an integral (the mean MTF): the grid points with ``f < f_max`` followed by ``f_max``
  itself, the MTF there linearly interpolated (for NumPy input exactly the grid value when
  ``f_max`` is a grid point; for torch the interpolation formula, equal up to rounding);
  :func:`band_frequencies` returns those abscissae;
* for a comparison of curves point by point: the grid points with ``0 < f <= f_max``
  (:func:`band_mask`; ``f = 0`` is left out because every MTF is 1 there).

The mean MTF is ``(1 / f_max) * integral_{f_0}^{f_max} MTF(f) df`` by the trapezoidal rule on
that band: the paper's "mean MTF below 1 lp/mm" with ``f_max = 1`` and frequencies in lp/mm,
independent of the grid spacing to second order. With ``f_max=None`` it is the mean over the
whole grid, ``integral_{f_0}^{f_{K-1}} / (f_{K-1} - f_0)``; on a grid that starts at 0 that is
the same number as ``f_max = f_{K-1}``, and the two differ only for a grid starting above 0.

:func:`mean_mtf` takes NumPy arrays (returns a float) or torch tensors (returns a tensor,
differentiable in the MTF, ``(...)`` for an ``(..., K)`` batch of curves).
"""
from __future__ import annotations

import math
from typing import Any

import numpy as np

__all__ = ["band_frequencies", "band_mask", "mean_mtf"]

_API = "airr.mtf.mean_mtf()"


def _is_tensor(x: Any) -> bool:
    return hasattr(x, "detach") and hasattr(x, "dim")  # torch tensors, without importing torch


def _check_grid(api: str, f: np.ndarray) -> None:
    if f.ndim != 1 or f.size < 2:
        raise ValueError(f"{api}: frequencies must be a 1-D grid of at least 2 points; got shape {tuple(f.shape)}.")
    if not (np.isfinite(f).all() and (np.diff(f) > 0).all()):
        raise ValueError(f"{api}: frequencies must be finite and strictly increasing; got {f!r}.")


def _check_f_max(api: str, f: np.ndarray, f_max: Any) -> float:
    """``f_max`` as a float in ``(max(f_0, 0), f_{K-1}]``, else one error line."""
    lo, hi = max(float(f[0]), 0.0), float(f[-1])
    try:
        x = float(f_max)
    except (TypeError, ValueError):
        x = math.nan
    if not (math.isfinite(x) and lo < x <= hi):
        raise ValueError(
            f"{api}: f_max must be in ({lo:.6g}, {hi:.6g}] (the curve's frequency range); got {f_max!r}."
        )
    return x


def band_frequencies(frequencies: np.ndarray, f_max: float, *, api: str = "airr.mtf.band_frequencies()") -> np.ndarray:
    """The abscissae of the band up to ``f_max``: grid points with ``f < f_max``, then ``f_max``.

    Args:
        frequencies: ``(K,)`` strictly increasing grid (any frequency unit).
        f_max: the band's end, same unit, in ``(max(f_0, 0), f_{K-1}]``.
        api: the name that starts an error message (the caller's API).

    Returns:
        ``(J,)`` float64, ``J <= K``, ending at ``f_max``.
    """
    f = np.asarray(frequencies, dtype=np.float64)
    _check_grid(api, f)
    x = _check_f_max(api, f, f_max)
    return np.concatenate([f[f < x], [x]])


def band_mask(frequencies: Any, f_max: float) -> Any:
    """``(K,)`` boolean mask of the grid points with ``0 < f <= f_max`` (NumPy or torch)."""
    return (frequencies > 0) & (frequencies <= f_max)


def mean_mtf(frequencies: Any, mtf: Any, f_max: float | None = None, *, api: str = _API) -> Any:
    """Mean MTF over the band up to ``f_max`` (module docstring: trapezoidal rule, end interpolated).

    Args:
        frequencies: ``(K,)`` strictly increasing grid, cycles per unit length (lp/mm).
        mtf: ``(..., K)`` MTF on that grid; NumPy (then 1-D) or a torch tensor (any batch).
        f_max: the band's end, same unit as ``frequencies``, in ``(max(f_0, 0), f_{K-1}]``;
            ``None``: the whole grid, divided by its span ``f_{K-1} - f_0``.
        api: the name that starts an error message (the caller's API).

    Returns:
        A float for NumPy input; for torch, a tensor of shape ``(...)`` with the MTF's graph.

    Raises:
        ValueError: for a grid that is not 1-D, increasing and finite, an MTF whose last
            dimension is not ``K``, or an ``f_max`` outside the grid's range.
    """
    if _is_tensor(mtf) or _is_tensor(frequencies):
        return _mean_torch(frequencies, mtf, f_max, api)
    f = np.asarray(frequencies, dtype=float)
    m = np.asarray(mtf, dtype=float)
    _check_grid(api, f)
    if m.shape != f.shape:
        raise ValueError(f"{api}: mtf must have the frequencies' shape {tuple(f.shape)}; got {tuple(m.shape)}.")
    if f_max is None:
        fx, mx, span = f, m, f[-1] - f[0]
    else:
        span = _check_f_max(api, f, f_max)
        fx = band_frequencies(f, span, api=api)
        mx = np.concatenate([m[: fx.size - 1], [np.interp(span, f, m)]])
    # (explicit trapezoid sum: np.trapezoid needs NumPy 2, the project allows 1.24)
    return float(np.sum(0.5 * (mx[1:] + mx[:-1]) * np.diff(fx)) / span)


def _mean_torch(frequencies: Any, mtf: Any, f_max: float | None, api: str) -> Any:
    import torch

    m = mtf if _is_tensor(mtf) else torch.as_tensor(np.asarray(mtf, dtype=np.float64))
    f = frequencies if _is_tensor(frequencies) else torch.as_tensor(np.asarray(frequencies), dtype=m.dtype)
    f = f.to(device=m.device)
    # checked in torch: the surrogate's path never reads a tensor back to NumPy
    if f.dim() != 1 or f.numel() < 2:
        raise ValueError(f"{api}: frequencies must be a 1-D grid of at least 2 points; got shape {tuple(f.shape)}.")
    if not bool(torch.isfinite(f).all() & (f[1:] > f[:-1]).all()):
        raise ValueError(f"{api}: frequencies must be finite and strictly increasing; got {f!r}.")
    if m.dim() < 1 or m.shape[-1] != f.numel():
        raise ValueError(f"{api}: mtf must end in the frequencies' length {f.numel()}; got shape {tuple(m.shape)}.")
    if f_max is None:
        return torch.trapezoid(m, f, dim=-1) / (f[-1] - f[0])
    x = _check_f_max(api, f.detach(), f_max)
    k = int(torch.searchsorted(f, torch.as_tensor(x, dtype=f.dtype, device=f.device)))  # f[:k] < f_max <= f[k]
    k = min(max(k, 1), f.numel() - 1)
    t = (x - f[k - 1]) / (f[k] - f[k - 1])
    m_end = m[..., k - 1] + t * (m[..., k] - m[..., k - 1])
    fx = torch.cat([f[:k], f.new_tensor([x])])
    mx = torch.cat([m[..., :k], m_end.unsqueeze(-1)], dim=-1)
    return torch.trapezoid(mx, fx, dim=-1) / x
