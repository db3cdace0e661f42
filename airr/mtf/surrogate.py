"""Differentiable slanted-edge MTF (torch): the exact estimator with gradients to the pixels.

The edge geometry (orientation, fitted edge, bins, window) does not depend differentiably on
the pixels, so it is computed detached by :func:`airr.mtf.geometry.fit_edge_geometry` (the
exact estimator's own fit) or supplied by the caller. Everything after it is linear in the
pixels up to the final magnitude: scatter-add into the normal-distance bins, interpolation
of empty bins, central difference, window, a DFT at any frequencies, normalisation by the
DC value and the exact derivative and bin-width corrections. On the same image and geometry
it reproduces :func:`airr.mtf.slanted_edge_mtf` to rounding (the same bins, empty-bin
interpolation, in-bin phase correction, window and spectral corrections).
"""
from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import torch
from torch import nn

from airr.mtf._common import check_oversampling, check_pixel_pitch, check_roi_array, check_roi_shape
from airr.mtf.geometry import EdgeGeometry, bin_plan, fit_edge_geometry, lsf_window
from airr.mtf.slanted_edge import MTFResult, default_frequencies_px

__all__ = ["SurrogateMTF", "surrogate_mtf", "SurrogateMTFModule"]

_API = "airr.surrogate_mtf()"


@dataclass
class SurrogateMTF:
    """Result of :func:`surrogate_mtf`.

    Attributes:
        frequencies: ``(K,)`` frequencies along the edge normal, cycles per unit of the pixel
            pitch (same device and dtype as the image).
        mtf: ``(K,)`` for an ``(H, W)`` image or ``(B, K)`` for ``(B, H, W)``; carries the
            autograd graph back to the pixels.
        geometry: the :class:`EdgeGeometry` used (a tuple of ``B`` of them for a batch); pass
            it back as ``geometry=`` to skip the fit on the next call.
    """

    frequencies: torch.Tensor
    mtf: torch.Tensor
    geometry: EdgeGeometry | tuple[EdgeGeometry, ...]

    def mean_mtf(self, f_max: float) -> torch.Tensor:
        """Differentiable mean MTF over ``0 <= f <= f_max`` (trapezoidal rule on ``frequencies``).

        Uses the grid points up to ``f_max`` and the MTF linearly interpolated at ``f_max``,
        like :meth:`MTFResult.mean_mtf`. Returns a scalar, or ``(B,)`` for a batch.
        """
        f = self.frequencies
        if f.numel() < 2 or not bool(torch.all(f[1:] > f[:-1])):
            raise ValueError("SurrogateMTF.mean_mtf(): needs an increasing frequency grid of at least 2 points.")
        fmax_grid = float(f[-1])
        if not (math.isfinite(f_max) and float(f[0]) < f_max <= fmax_grid):
            raise ValueError(
                f"SurrogateMTF.mean_mtf(): f_max must be in ({float(f[0]):.6g}, {fmax_grid:.6g}]; got {f_max!r}."
            )
        k = int(torch.searchsorted(f, torch.as_tensor(f_max, dtype=f.dtype, device=f.device)))
        k = min(max(k, 1), f.numel() - 1)  # f[k-1] < f_max <= f[k]
        t = (f_max - f[k - 1]) / (f[k] - f[k - 1])
        m_end = self.mtf[..., k - 1] + t * (self.mtf[..., k] - self.mtf[..., k - 1])
        fx = torch.cat([f[:k], f.new_tensor([f_max])])
        mx = torch.cat([self.mtf[..., :k], m_end.unsqueeze(-1)], dim=-1)
        return torch.trapezoid(mx, fx, dim=-1) / f_max


def _as_geometries(api: str, geometry, batch: int, shape: tuple[int, int]) -> tuple[EdgeGeometry, ...] | None:
    if geometry is None:
        return None
    if isinstance(geometry, (MTFResult, SurrogateMTF)):
        geometry = geometry.geometry
    if isinstance(geometry, EdgeGeometry):
        geoms = (geometry,) * batch
    elif isinstance(geometry, Sequence) and all(isinstance(g, EdgeGeometry) for g in geometry):
        geoms = tuple(geometry)
        if len(geoms) == 1:
            geoms = geoms * batch
        if len(geoms) != batch:
            raise ValueError(f"{api}: got {len(geoms)} geometries for a batch of {batch}; pass one or {batch}.")
    else:
        raise ValueError(
            f"{api}: geometry must be None, an EdgeGeometry, a sequence of them, an MTFResult or a "
            f"SurrogateMTF; got {type(geometry).__name__}."
        )
    for g in geoms:
        if tuple(g.shape) != tuple(shape):
            raise ValueError(f"{api}: geometry was fitted on a {g.shape} ROI, the image is {tuple(shape)}.")
    return geoms


class _Plan:
    """Batched gather/scatter indices of a tuple of geometries (padded to a common length)."""

    def __init__(self, geoms: tuple[EdgeGeometry, ...], device: torch.device, dtype: torch.dtype):
        n = max(g.n_bins for g in geoms)
        idx, cnt, left, right, wl, win, shf, trans = [], [], [], [], [], [], [], []
        for i, g in enumerate(geoms):
            p = bin_plan(g)
            off = i * n
            idx.append(p.index + off)
            c = np.ones(n)
            c[: g.n_bins] = np.maximum(p.counts, 1)
            cnt.append(c)
            lf = np.arange(n) + off
            rt = np.arange(n) + off
            w = np.ones(n)
            lf[: g.n_bins] = p.fill_left + off
            rt[: g.n_bins] = p.fill_right + off
            w[: g.n_bins] = p.fill_weight
            left.append(lf)
            right.append(rt)
            wl.append(w)
            ww = np.zeros(n - 2)
            ww[: g.n_bins - 2] = lsf_window(g)
            win.append(ww)
            sh = np.zeros(n - 2)
            sh[: g.n_bins - 2] = p.slope_shift[1:-1]
            shf.append(sh)
            trans.append(g.transposed)
        self.n_bins = n
        self.transposed = trans
        self.index = torch.as_tensor(np.concatenate(idx), device=device)
        self.counts = torch.as_tensor(np.stack(cnt), device=device, dtype=dtype)
        self.left = torch.as_tensor(np.concatenate(left), device=device)
        self.right = torch.as_tensor(np.concatenate(right), device=device)
        self.wl = torch.as_tensor(np.concatenate(wl), device=device, dtype=dtype)
        self.window = torch.as_tensor(np.stack(win), device=device, dtype=dtype)
        self.shift = torch.as_tensor(np.stack(shf), device=device, dtype=dtype)
        self.box = torch.as_tensor([bin_plan(g).box_px for g in geoms], device=device, dtype=dtype)


_PLAN_CACHE: dict[tuple, _Plan] = {}


def _plan_for(geoms: tuple[EdgeGeometry, ...], device: torch.device, dtype: torch.dtype) -> _Plan:
    """Cached :class:`_Plan` (an optimisation loop calls with the same geometry every step)."""
    key = (geoms, str(device), dtype)
    plan = _PLAN_CACHE.get(key)
    if plan is None:
        if len(_PLAN_CACHE) >= 16:
            _PLAN_CACHE.pop(next(iter(_PLAN_CACHE)))
        plan = _PLAN_CACHE[key] = _Plan(geoms, device, dtype)
    return plan


_BASIS_CACHE: dict[tuple, tuple[torch.Tensor, torch.Tensor]] = {}


def _dft_basis(f_px: torch.Tensor, n: int, bin_px: float) -> tuple[torch.Tensor, torch.Tensor]:
    """``(N, K)`` cosine and sine of ``2 pi f_k x_n`` at the LSF samples ``x_n = n bin_px``.

    Cached by the grid's values: an optimisation loop evaluates the same grid every step, so
    the two large elementwise passes (slow under CPU thread contention) happen once.
    """
    key = (n, bin_px, f_px.device, f_px.dtype, tuple(f_px.detach().cpu().tolist()))
    hit = _BASIS_CACHE.get(key)
    if hit is None:
        pos = torch.arange(n, device=f_px.device, dtype=f_px.dtype) * bin_px
        phase = (2.0 * math.pi) * pos[:, None] * f_px.detach()[None, :]
        if len(_BASIS_CACHE) >= 8:
            _BASIS_CACHE.pop(next(iter(_BASIS_CACHE)))
        hit = _BASIS_CACHE[key] = (torch.cos(phase), torch.sin(phase))
    return hit


def surrogate_mtf(
    image: torch.Tensor,
    pixel_pitch: float = 1.0,
    *,
    frequencies: torch.Tensor | np.ndarray | Sequence[float] | None = None,
    geometry: EdgeGeometry | Sequence[EdgeGeometry] | MTFResult | SurrogateMTF | None = None,
    oversampling: int = 4,
    fit_order: int = 1,
    window: str = "auto",
) -> SurrogateMTF:
    """Slanted-edge MTF as a differentiable function of the pixel values.

    Args:
        image: ``(H, W)`` or ``(B, H, W)`` floating tensor, linear intensities; any device.
            Call with gradients enabled on it (or on what produced it) to get gradients.
        pixel_pitch: pixel pitch in any length unit (positive); frequencies are in cycles per
            that unit (lp/mm for mm).
        frequencies: ``(K,)`` frequencies (cycles per unit of the pitch) to evaluate at; each
            must be in ``[0, oversampling / 2)`` cycles/pixel. Default: the exact
            estimator's grid (0 to 1 cycle/pixel, step 1/256 cycle/pixel for ROIs up to
            256 px) of the first image's geometry.
        geometry: a previous fit to reuse, as an :class:`EdgeGeometry` (one for all, or one
            per batch item), an :class:`MTFResult` or a :class:`SurrogateMTF`. Default: fit
            each image, detached, with the exact estimator's method.
        oversampling, fit_order, window: as in :func:`airr.mtf.slanted_edge_mtf` (used only
            when ``geometry`` is None).

    Returns:
        :class:`SurrogateMTF` whose ``mtf`` is ``(K,)`` or ``(B, K)``, in the image's dtype
        and on its device.

    Raises:
        ValueError: for a non-tensor, a non-floating dtype, a shape other than 2-D or 3-D,
            NaN/Inf values, an ROI under 16 px, a non-positive pitch, frequencies out of
            range, or a geometry of another shape; and what the exact fit raises.
    """
    if not isinstance(image, torch.Tensor):
        raise ValueError(f"{_API}: image must be a torch.Tensor (H, W) or (B, H, W); got {type(image).__name__}.")
    if not image.is_floating_point():
        raise ValueError(f"{_API}: image must be a floating tensor; got dtype {image.dtype}.")
    if image.ndim not in (2, 3):
        raise ValueError(f"{_API}: image must be (H, W) or batched (B, H, W); got shape {tuple(image.shape)}.")
    pitch = check_pixel_pitch(_API, pixel_pitch)
    check_roi_shape(_API, tuple(image.shape))
    batched = image.ndim == 3
    x = image if batched else image.unsqueeze(0)
    b, h, w = x.shape
    if b == 0:
        raise ValueError(f"{_API}: the batch is empty; got shape {tuple(image.shape)}.")

    geoms = _as_geometries(_API, geometry, b, (h, w))
    if geoms is not None and not bool(torch.isfinite(x.detach().sum())):
        # one reduction instead of an elementwise pass: NaN or Inf anywhere makes the sum so
        bad = x.detach()
        raise ValueError(
            f"{_API}: image contains {int(torch.isnan(bad).sum())} NaN and {int(torch.isinf(bad).sum())} Inf "
            "values; all pixels must be finite."
        )
    if geoms is None:
        oversampling = check_oversampling(_API, oversampling)
        # (check_roi_array refuses NaN/Inf, constant and tiny images with the exact's messages)
        detached = x.detach().cpu().numpy()  # float64 per item in check_roi_array (NumPy, 1 thread)
        geoms = tuple(
            fit_edge_geometry(check_roi_array(_API, detached[i]), oversampling=oversampling,
                              fit_order=fit_order, window=window)[0]
            for i in range(b)
        )
    osamp = {g.oversampling for g in geoms}
    if len(osamp) != 1:
        raise ValueError(f"{_API}: the geometries mix oversampling factors {sorted(osamp)}; use one.")
    bin_px = geoms[0].bin_px

    dev, dt = x.device, x.dtype
    if frequencies is None:
        f_px = torch.as_tensor(default_frequencies_px(geoms[0]), device=dev, dtype=dt)
        f_out = f_px / pitch
    else:
        f = torch.as_tensor(frequencies, device=dev, dtype=dt).reshape(-1)
        if f.numel() == 0 or not bool(torch.isfinite(f).all()):
            raise ValueError(f"{_API}: frequencies must be a non-empty 1-D set of finite values.")
        f_px = f * pitch
        f_out = f
        limit = 0.5 / bin_px
        if bool((f_px < 0).any()) or bool((f_px >= limit).any()):
            raise ValueError(
                f"{_API}: frequencies must lie in [0, {limit / pitch:.6g}) cycles per unit of the pitch "
                f"(0 to oversampling/2 cycles/px); got {float(f.min()):.6g} to {float(f.max()):.6g}."
            )

    plan = _plan_for(geoms, dev, dt)
    # Analysed frame: near-horizontal edges are transposed (per item).
    if any(plan.transposed):
        x = torch.stack([xi.transpose(0, 1) if t else xi for xi, t in zip(x, plan.transposed)])
    flat = x.reshape(-1)
    n = plan.n_bins
    sums = torch.zeros(b * n, device=dev, dtype=dt).index_add(0, plan.index, flat)
    raw = sums.view(b, n) / plan.counts
    rawf = raw.reshape(-1)
    filled = (plan.wl * rawf[plan.left] + (1.0 - plan.wl) * rawf[plan.right]).view(b, n)
    # first-order move of each bin mean from its mean sample position to the bin centre
    inner = filled[:, 1:-1] + plan.shift * (filled[:, 2:] - filled[:, :-2])
    esf = torch.cat([filled[:, :1], inner, filled[:, -1:]], dim=1)
    lsf = 0.5 * (esf[:, 2:] - esf[:, :-2]) * plan.window  # (B, N-2)
    # DFT at arbitrary frequencies; |.| does not depend on each item's origin.
    cos_b, sin_b = _dft_basis(f_px, n - 2, bin_px)
    re = lsf @ cos_b
    im = lsf @ sin_b
    mag = torch.sqrt(torch.clamp(re * re + im * im, min=torch.finfo(dt).tiny))
    dc = lsf.sum(dim=1, keepdim=True).abs()
    if not bool((dc > 0).all()):
        raise ValueError(
            f"{_API}: no edge step inside the geometry's window (the LSF sums to 0); is the image constant, "
            "or the geometry fitted on a different scene?"
        )
    corr = torch.sinc(2.0 * f_px * bin_px)[None, :] * torch.sinc(f_px[None, :] * plan.box[:, None])
    mtf = mag / dc / corr
    if not batched:
        mtf = mtf[0]
    return SurrogateMTF(frequencies=f_out, mtf=mtf, geometry=geoms if batched else geoms[0])


class SurrogateMTFModule(nn.Module):
    """:func:`surrogate_mtf` as a module: stores the pitch, frequencies and geometry.

    Args:
        pixel_pitch: see :func:`surrogate_mtf`.
        frequencies: ``(K,)`` fixed frequency grid (cycles per unit of the pitch), or None.
        geometry: fixed geometry (e.g. an :class:`MTFResult` of the target), or None to fit
            every call.
    """

    def __init__(self, pixel_pitch: float = 1.0, frequencies: torch.Tensor | None = None,
                 geometry: EdgeGeometry | Sequence[EdgeGeometry] | MTFResult | SurrogateMTF | None = None):
        super().__init__()
        self.pixel_pitch = check_pixel_pitch("airr.SurrogateMTFModule()", pixel_pitch)
        self.frequencies = frequencies
        self.geometry = geometry

    def forward(self, image: torch.Tensor) -> SurrogateMTF:
        return surrogate_mtf(image, self.pixel_pitch, frequencies=self.frequencies, geometry=self.geometry)
