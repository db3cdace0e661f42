"""Differentiable slanted-edge MTF (torch): the exact estimator with gradients to the pixels.

Without a supplied geometry the surrogate fits each ROI's edge itself, in torch, batched and on
the image's device (:mod:`airr.mtf._torch_geometry`): the exact estimator's fit step for step
(orientation, polarity, a coarse edge at the peak of the Gaussian-smoothed row derivative, two
Hann-weighted centroid passes per row with a weighted, outlier-rejecting line fit, 4x
oversampled bins, noise estimate and LSF window), so it reproduces
:func:`airr.mtf.slanted_edge_mtf` to rounding without calling it. With a supplied geometry (an
:class:`EdgeGeometry`, an :class:`MTFResult` or a previous :class:`SurrogateMTF`) it uses that
one, as a fit does with the capture's own geometry.

**Gradients.** The geometry is detached: the fit reads ``image.detach()`` and the MTF is
differentiated at the fitted geometry held fixed. What the pixels reach through the geometry
is piecewise constant (which bin each pixel falls in, the window's extent) or a small smooth
term (the fitted edge moves the in-bin phase correction and the window centre); the MTF of a
fixed estimator is what a loss on an MTF needs, and the same geometry reused every step keeps
an optimisation's objective fixed. Everything after the geometry is linear in the pixels up to
the final magnitude: scatter-add into the normal-distance bins, interpolation of empty bins,
in-bin phase correction, central difference, window, a DFT at any frequencies, normalisation
by the DC value and the exact derivative and bin-width corrections.
"""
from __future__ import annotations

import math
import types
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np
import torch
from torch import nn

from airr._cache import LRUCache
from airr._validate import number
from airr.mtf._common import check_oversampling, check_pixel_pitch, check_roi_shape
from airr.mtf._torch_geometry import SpectralPlan, fit_edge_plan, plan_from_arrays
from airr.mtf.geometry import EdgeGeometry, bin_plan, lsf_window
from airr.mtf.slanted_edge import MTFResult, default_frequencies_px

__all__ = ["SurrogateMTF", "surrogate_mtf", "SurrogateMTFModule"]

_API = "airr.surrogate_mtf()"
_WINDOWS = ("auto", "none", "hann")


@dataclass
class SurrogateMTF:
    """Result of :func:`surrogate_mtf`.

    Attributes:
        frequencies: ``(K,)`` frequencies along the edge normal, cycles per unit of the pixel
            pitch (same device and dtype as the image).
        mtf: ``(K,)`` for an ``(H, W)`` image or ``(B, K)`` for ``(B, H, W)``; carries the
            autograd graph back to the pixels.
        geometry: the :class:`EdgeGeometry` used (a tuple of ``B`` of them for a batch); pass
            it (or this result) back as ``geometry=`` to skip the fit on the next call. After
            the surrogate's own fit it is read from the device on first access.
    """

    frequencies: torch.Tensor
    mtf: torch.Tensor
    _geometry: EdgeGeometry | tuple[EdgeGeometry, ...] | None = field(default=None, repr=False)
    _lazy: Callable[[], EdgeGeometry | tuple[EdgeGeometry, ...]] | None = field(default=None, repr=False,
                                                                                compare=False)
    _plan: SpectralPlan | None = field(default=None, repr=False, compare=False)
    _shape: tuple[int, int] = field(default=(0, 0), repr=False, compare=False)

    @property
    def geometry(self) -> EdgeGeometry | tuple[EdgeGeometry, ...]:
        if self._geometry is None and self._lazy is not None:
            self._geometry, self._lazy = self._lazy(), None
        return self._geometry

    def mean_mtf(self, f_max: float) -> torch.Tensor:
        """Differentiable mean MTF over ``0 <= f <= f_max`` (trapezoidal rule on ``frequencies``).

        Uses the grid points up to ``f_max`` and the MTF linearly interpolated at ``f_max``,
        like :meth:`MTFResult.mean_mtf`. Returns a scalar, or ``(B,)`` for a batch.
        """
        from airr.mtf.band import mean_mtf

        return mean_mtf(self.frequencies, self.mtf, f_max, api="SurrogateMTF.mean_mtf()")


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


def _numpy_plan(geoms: tuple[EdgeGeometry, ...], device: torch.device) -> SpectralPlan:
    """The :class:`SpectralPlan` of supplied geometries (their NumPy bin plans, cached)."""
    n = max(g.n_bins for g in geoms)
    items = []
    for g in geoms:
        p = bin_plan(g)
        idx = p.index
        if g.transposed:  # the plan indexes the analysed (W, H) frame; the spectrum reads (H, W)
            idx = idx.reshape(g.shape[1], g.shape[0]).T.ravel()
        items.append(dict(  # (the plan's arrays are read-only: copies)
            index=torch.from_numpy(np.array(idx)), counts=torch.from_numpy(np.array(p.counts)),
            left=torch.from_numpy(np.array(p.fill_left)), right=torch.from_numpy(np.array(p.fill_right)),
            weight_left=torch.from_numpy(np.array(p.fill_weight)),
            shift=torch.from_numpy(np.array(p.slope_shift[1:-1])), window=torch.from_numpy(lsf_window(g)),
            box_px=p.box_px, n_b=g.n_bins,
        ))
    return plan_from_arrays(items, n, geoms[0].bin_px, device)


_PLAN_CACHE: LRUCache[SpectralPlan] = LRUCache(16)


def _plan_for(geoms: tuple[EdgeGeometry, ...], device: torch.device) -> SpectralPlan:
    """Cached plan of supplied geometries (an optimisation loop calls with the same one every step)."""
    key = (geoms, str(device))
    plan = _PLAN_CACHE.get(key)
    if plan is None:
        with torch.inference_mode(False):  # cached: normal tensors, usable by autograd later
            plan = _numpy_plan(geoms, device)
        _PLAN_CACHE.put(key, plan)
    return plan


_BASIS_CACHE: LRUCache[tuple[torch.Tensor, torch.Tensor]] = LRUCache(8)


def _dft_basis(f_px: torch.Tensor, n: int, bin_px: float) -> tuple[torch.Tensor, torch.Tensor]:
    """``(N, K)`` cosine and sine of ``2 pi f_k x_n`` at the LSF samples ``x_n = n bin_px``.

    Cached by the grid's values: an optimisation loop evaluates the same grid every step, so
    the two large elementwise passes (slow under CPU thread contention) happen once.
    """
    key = (n, bin_px, f_px.device, f_px.dtype, tuple(f_px.detach().cpu().tolist()))
    hit = _BASIS_CACHE.get(key)
    if hit is None:
        with torch.inference_mode(False):  # cached: normal tensors, usable by autograd later
            pos = torch.arange(n, device=f_px.device, dtype=f_px.dtype) * bin_px
            phase = (2.0 * math.pi) * pos[:, None] * f_px.detach().clone()[None, :]
            hit = (torch.cos(phase), torch.sin(phase))
        _BASIS_CACHE.put(key, hit)
    return hit



def _reusable_plan(geometry, batch: int, shape: tuple[int, int], device: torch.device) -> SpectralPlan | None:
    """The plan a previous :class:`SurrogateMTF` carries, if it fits this batch (else None)."""
    if not isinstance(geometry, SurrogateMTF) or geometry._plan is None or geometry._shape != tuple(shape):
        return None
    plan = geometry._plan
    if plan.batch == 1 and batch > 1:
        plan = plan.repeat(batch)
    if plan.batch != batch:
        return None
    if plan.index.device != device:
        plan = SpectralPlan(**{k: (v.to(device) if isinstance(v, torch.Tensor) else v)
                               for k, v in vars(plan).items()})
    return plan


def _check_fit_settings(oversampling: int, fit_order: int, window: str) -> int:
    oversampling = check_oversampling(_API, oversampling)
    number(f"{_API}: fit_order", fit_order, integer=True, ge=1, le=5)
    if not isinstance(window, str) or window not in _WINDOWS:
        raise ValueError(f"{_API}: unknown window {window!r}; allowed: {', '.join(_WINDOWS)}.")
    return oversampling


def _default_grid(plan: SpectralPlan) -> np.ndarray:
    """The exact estimator's frequency grid (cycles/px) for the plan's first item."""
    first = types.SimpleNamespace(n_bins=int(plan.item_bins[0]), oversampling=round(1.0 / plan.bin_px),
                                  bin_px=plan.bin_px)  # what default_frequencies_px reads of a geometry
    return default_frequencies_px(first)


def _spectrum(x: torch.Tensor, plan: SpectralPlan, f_px: torch.Tensor) -> torch.Tensor:
    """``(B, K)`` MTF of the ``(B, H, W)`` pixels ``x`` through ``plan`` (differentiable in ``x``)."""
    b = x.shape[0]
    dt, dev = x.dtype, x.device
    n = plan.n_bins
    bin_px = plan.bin_px
    sums = torch.zeros(b * n, device=dev, dtype=dt).index_add(0, plan.index, x.reshape(-1))
    raw = sums.view(b, n) / plan.counts.to(dt)
    rawf = raw.reshape(-1)
    wl = plan.weight_left.to(dt)
    filled = (wl * rawf[plan.left] + (1.0 - wl) * rawf[plan.right]).view(b, n)
    # first-order move of each bin mean from its mean sample position to the bin centre
    inner = filled[:, 1:-1] + plan.shift.to(dt) * (filled[:, 2:] - filled[:, :-2])
    esf = torch.cat([filled[:, :1], inner, filled[:, -1:]], dim=1)
    lsf = 0.5 * (esf[:, 2:] - esf[:, :-2]) * plan.window.to(dt)  # (B, N-2)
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
    corr = torch.sinc(2.0 * f_px * bin_px)[None, :] * torch.sinc(f_px[None, :] * plan.box_px.to(dt)[:, None])
    return mag / dc / corr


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
            per batch item), an :class:`MTFResult` or a :class:`SurrogateMTF` (whose sampling
            plan is then reused as it is). Default: fit each image in torch, detached, with
            the exact estimator's method (module docstring).
        oversampling, fit_order, window: as in :func:`airr.mtf.slanted_edge_mtf` (used only
            when ``geometry`` is None).

    Returns:
        :class:`SurrogateMTF` whose ``mtf`` is ``(K,)`` or ``(B, K)``, in the image's dtype
        and on its device; differentiable in the pixels at the geometry held fixed.

    Raises:
        ValueError: for a non-tensor, a non-floating dtype, a shape other than 2-D or 3-D,
            NaN/Inf values, a constant image, an ROI under 16 px, a non-positive pitch, bad
            ``oversampling``, ``fit_order`` or ``window``, frequencies out of range, a
            geometry of another shape, or an image whose rows give no edge location.
    """
    if not isinstance(image, torch.Tensor):
        raise ValueError(f"{_API}: image must be a torch.Tensor (H, W) or (B, H, W); got {type(image).__name__}.")
    if not image.is_floating_point():
        raise ValueError(f"{_API}: image must be a floating tensor; got dtype {image.dtype}.")
    if image.ndim not in (2, 3):
        raise ValueError(f"{_API}: image must be (H, W) or batched (B, H, W); got shape {tuple(image.shape)}.")
    pitch = check_pixel_pitch(_API, pixel_pitch)
    check_roi_shape(_API, tuple(image.shape))
    oversampling = _check_fit_settings(oversampling, fit_order, window)
    batched = image.ndim == 3
    x = image if batched else image.unsqueeze(0)
    b, h, w = x.shape
    if b == 0:
        raise ValueError(f"{_API}: the batch is empty; got shape {tuple(image.shape)}.")
    if not bool(torch.isfinite(x.detach().sum())):
        # one reduction instead of an elementwise pass: NaN or Inf anywhere makes the sum so
        bad = x.detach()
        raise ValueError(
            f"{_API}: image contains {int(torch.isnan(bad).sum())} NaN and {int(torch.isinf(bad).sum())} Inf "
            "values; all pixels must be finite."
        )
    dev, dt = x.device, x.dtype

    fit = None
    geoms = None
    plan = _reusable_plan(geometry, b, (h, w), dev)
    if plan is None and geometry is not None:
        geoms = _as_geometries(_API, geometry, b, (h, w))
        osamp = {g.oversampling for g in geoms}
        if len(osamp) != 1:
            raise ValueError(f"{_API}: the geometries mix oversampling factors {sorted(osamp)}; use one.")
        plan = _plan_for(geoms, dev)
    elif plan is None:
        try:
            fit = fit_edge_plan(x, oversampling=oversampling, fit_order=int(fit_order), window=window)
        except ValueError as e:
            # a constant item always ends here (its centroid rows carry no weight), so the pass
            # that names it is paid only on this path, not on every call
            _refuse_constant(x, batched)
            raise ValueError(f"{_API}: {e}") from None
        plan = fit.plan
    bin_px = plan.bin_px

    if frequencies is None:
        f_px = torch.as_tensor(_default_grid(plan), device=dev, dtype=dt)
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

    mtf = _spectrum(x, plan, f_px)
    if not batched:
        mtf = mtf[0]
    if geoms is not None:
        known, lazy = (geoms if batched else geoms[0]), None
    elif fit is not None:
        known, lazy = None, (fit.geometries if batched else (lambda: fit.geometries()[0]))
    else:  # the plan of a previous result, reused
        known, lazy = None, (lambda: _per_item(geometry.geometry, b, batched))
    return SurrogateMTF(frequencies=f_out, mtf=mtf, _geometry=known, _lazy=lazy, _plan=plan, _shape=(h, w))


def _refuse_constant(x: torch.Tensor, batched: bool) -> None:
    """One error line naming the first constant item of ``x`` ``(B, H, W)``, if there is one."""
    flat = x.detach().reshape(x.shape[0], -1)
    lo, hi = torch.aminmax(flat, dim=1)
    const = hi == lo
    if bool(const.any()):
        i = int(torch.nonzero(const)[0, 0])
        which = f"image {i} of the batch" if batched else "image"
        raise ValueError(f"{_API}: {which} is constant (every pixel = {float(flat[i, 0])!r}); it has no edge.")


def _per_item(geometry, batch: int, batched: bool):
    """A previous result's geometry as this call's: one per item of ``batch`` (or one)."""
    geoms = (geometry,) if isinstance(geometry, EdgeGeometry) else tuple(geometry)
    if len(geoms) == 1:
        geoms = geoms * batch
    return geoms if batched else geoms[0]


class SurrogateMTFModule(nn.Module):
    """:func:`surrogate_mtf` as a module: stores the pitch, frequencies and geometry.

    Args:
        pixel_pitch: see :func:`surrogate_mtf`.
        frequencies: ``(K,)`` fixed frequency grid (cycles per unit of the pitch), or None.
        geometry: fixed geometry (e.g. an :class:`MTFResult` of the target), or None to fit
            every call (in torch, detached).
    """

    def __init__(self, pixel_pitch: float = 1.0, frequencies: torch.Tensor | None = None,
                 geometry: EdgeGeometry | Sequence[EdgeGeometry] | MTFResult | SurrogateMTF | None = None):
        super().__init__()
        self.pixel_pitch = check_pixel_pitch("airr.SurrogateMTFModule()", pixel_pitch)
        self.frequencies = frequencies
        self.geometry = geometry

    def forward(self, image: torch.Tensor) -> SurrogateMTF:
        return surrogate_mtf(image, self.pixel_pitch, frequencies=self.frequencies, geometry=self.geometry)
