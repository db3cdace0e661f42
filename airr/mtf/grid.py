"""An image's slanted-edge MTF on a chosen frequency grid: :func:`mtf_on_grid`.

The one place that turns "measure the MTF of this image at these frequencies" into a call of
an estimator:

* ``method="exact"``: :func:`airr.mtf.slanted_edge_mtf` on the image as float64 NumPy (a
  tensor is detached), then the curve linearly interpolated at ``frequencies``
  (``np.interp``; nothing is extrapolated: the grid must lie in the estimator's range). The
  result is NumPy.
* ``method="surrogate"``: :func:`airr.mtf.surrogate_mtf` on the image as float64 torch,
  evaluated directly at ``frequencies`` (no interpolation) and differentiable in the pixels
  (the image is not detached). The result is torch.

Without ``frequencies`` the estimator's own grid is returned (0 to 1 cycle/pixel).
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Sequence

import numpy as np
import torch

from airr.mtf.band import mean_mtf
from airr.mtf.geometry import EdgeGeometry
from airr.mtf.slanted_edge import MTFResult, slanted_edge_mtf
from airr.mtf.surrogate import SurrogateMTF, surrogate_mtf

__all__ = ["MTF_METHODS", "MTFOnGrid", "mtf_on_grid"]

_API = "airr.mtf.mtf_on_grid()"

#: The MTF estimators: ``exact`` (:func:`airr.mtf.slanted_edge_mtf`, NumPy) and ``surrogate``
#: (:func:`airr.mtf.surrogate_mtf`, the differentiable torch one a fit uses).
MTF_METHODS = ("exact", "surrogate")


@dataclass
class MTFOnGrid:
    """Result of :func:`mtf_on_grid`.

    Attributes:
        frequencies: ``(K,)`` frequencies along the edge normal, cycles per unit of the
            pitch (lp/mm for a pitch in mm): the requested grid, or the estimator's own.
            float64 NumPy for ``exact``, a float64 tensor for ``surrogate``.
        mtf: ``(K,)`` (``(B, K)`` for a surrogate batch) MTF on ``frequencies``; NumPy for
            ``exact``, a tensor carrying the pixels' autograd graph for ``surrogate``.
        method: the estimator, one of :data:`MTF_METHODS`.
        estimate: the estimator's own result on its native grid (:class:`MTFResult` or
            :class:`SurrogateMTF`): warnings, MTF50, ESF, ...
    """

    frequencies: np.ndarray | torch.Tensor
    mtf: np.ndarray | torch.Tensor
    method: str
    estimate: MTFResult | SurrogateMTF

    @property
    def geometry(self) -> EdgeGeometry | tuple[EdgeGeometry, ...] | None:
        """The fitted edge geometry; pass it back as ``geometry=`` to reuse the fit."""
        return self.estimate.geometry

    def at(self, frequencies: np.ndarray | torch.Tensor | Sequence[float]) -> np.ndarray:
        """``(J,)`` this curve linearly interpolated at ``frequencies`` (float64 NumPy, detached).

        Nothing is extrapolated: ``frequencies`` must lie in ``[frequencies[0], frequencies[-1]]``. One curve
        only (a surrogate batch: index the estimate instead).
        """
        f_own = _to_numpy(self.frequencies)
        m_own = _to_numpy(self.mtf)
        if m_own.shape != f_own.shape:
            raise ValueError(f"MTFOnGrid.at(): needs one curve; this result's mtf has shape {tuple(m_own.shape)}.")
        f = _grid_numpy("MTFOnGrid.at()", frequencies, float(f_own[0]), float(f_own[-1]))
        return np.interp(f, f_own, m_own)

    def mean_mtf(self, f_max: float | None = None) -> float | torch.Tensor:
        """:func:`airr.mtf.mean_mtf` of this curve (``None``: over the whole grid)."""
        return mean_mtf(self.frequencies, self.mtf, f_max, api="MTFOnGrid.mean_mtf()")


def _to_numpy(x: Any) -> np.ndarray:
    if isinstance(x, torch.Tensor):
        x = x.detach().cpu().numpy()
    return np.asarray(x, dtype=np.float64)


def _grid_numpy(api: str, frequencies: Any, f_low: float, f_top: float) -> np.ndarray:
    f = _to_numpy(frequencies)
    if f.ndim != 1 or f.size < 1:
        raise ValueError(f"{api}: frequencies must be a non-empty 1-D grid; got shape {tuple(f.shape)}.")
    bad = ~np.isfinite(f) | (f < f_low) | (f > f_top)
    if bad.any():
        raise ValueError(
            f"{api}: frequencies must be finite and in [{f_low:.6g}, {f_top:.6g}] (the curve's range, nothing is "
            f"extrapolated); got {float(f[bad][0])!r}."
        )
    return f


def mtf_on_grid(
    image: np.ndarray | torch.Tensor,
    pixel_pitch_mm: float,
    frequencies: np.ndarray | torch.Tensor | Sequence[float] | None = None,
    *,
    method: str = "exact",
    geometry: EdgeGeometry | Sequence[EdgeGeometry] | MTFResult | SurrogateMTF | None = None,
    oversampling: int = 4,
    api: str = _API,
) -> MTFOnGrid:
    """The slanted-edge MTF of ``image`` at ``frequencies`` by the chosen estimator (module docstring).

    Args:
        image: ``(H, W)`` image holding one slanted edge, linear intensities, NumPy or torch
            (``surrogate`` also takes a ``(B, H, W)`` batch).
        pixel_pitch_mm: pixel pitch (mm, or any length unit: frequencies are per that unit).
        frequencies: ``(K,)`` grid to return the MTF on, cycles per unit of the pitch;
            ``None``: the estimator's own grid.
        method: ``exact`` or ``surrogate`` (:data:`MTF_METHODS`).
        geometry: ``surrogate`` only: a previous edge fit to reuse (as in
            :func:`airr.mtf.surrogate_mtf`); default: fit the image.
        oversampling: ESF bins per pixel (as in :func:`airr.mtf.slanted_edge_mtf`).
        api: the name that starts an error message (a caller's API).

    Returns:
        :class:`MTFOnGrid`.

    Raises:
        ValueError: for an unknown method, a geometry with ``exact``, frequencies outside
            the estimator's range, and everything the estimator refuses.
    """
    if method not in MTF_METHODS:
        raise ValueError(f"{api}: method={method!r} is unknown; allowed: {', '.join(MTF_METHODS)}.")
    if method == "exact":
        if geometry is not None:
            raise ValueError(
                f"{api}: geometry={type(geometry).__name__} is only used by method='surrogate'; the exact "
                "estimator fits the edge itself (pass geometry=None)."
            )
        arr = image.detach().cpu().numpy() if isinstance(image, torch.Tensor) else np.asarray(image)
        res = slanted_edge_mtf(np.asarray(arr, dtype=np.float64), pixel_pitch_mm, oversampling=oversampling)
        native = MTFOnGrid(_to_numpy(res.frequencies), _to_numpy(res.mtf), method, res)
        if frequencies is None:
            return native
        f = _grid_numpy(api, frequencies, float(native.frequencies[0]), float(native.frequencies[-1]))
        return MTFOnGrid(f, native.at(f), method, res)
    t = image if isinstance(image, torch.Tensor) else torch.as_tensor(np.asarray(image))
    res = surrogate_mtf(t.to(torch.float64), pixel_pitch_mm, frequencies=frequencies, geometry=geometry,
                        oversampling=oversampling)
    return MTFOnGrid(res.frequencies, res.mtf, method, res)
