"""The slanted-edge geometry of :mod:`airr.mtf.geometry`, batched in torch (the surrogate's own fit).

:func:`fit_edge_plan` runs the exact estimator's fit (:func:`airr.mtf.geometry.fit_edge_geometry`)
step for step on a ``(B, H, W)`` batch without leaving torch, on the batch's device: orientation
from the gradient energies, polarity, a coarse per-row edge at the peak of the Gaussian-smoothed
row derivative (kornia's kernel) with a robust line through it, the centroid window sized from
a coarse ESF, two passes of a Hann-weighted centroid of the row derivative with a weighted,
outlier-rejecting polynomial fit, the 4x oversampled bins (counts, empty-bin interpolation,
in-bin phase correction, equivalent box width), the noise estimate and the LSF window (its
extent from the LSF smoothed by kornia's Gaussian kernel). On the same image it gives the exact
fit's geometry to ~1e-9 px (the coarse smoothing runs in float32; the centroid passes shrink
its error), so the surrogate's MTF matches the exact estimator's to ~1e-9.

The geometry is **detached**: it is computed from ``image.detach()`` in float64, and the
surrogate's MTF is differentiated at a fixed geometry (see :mod:`airr.mtf.surrogate`).

Frame and conventions: those of :mod:`airr.mtf.geometry` (the "analysed frame", where a
near-horizontal edge is transposed so that the edge crosses every row).
"""
from __future__ import annotations

import contextlib
import dataclasses
import math
import threading
from dataclasses import dataclass

import kornia
import torch
import torch.nn.functional as F

from airr._cache import LRUCache
from airr._threads import torch_threads
from airr.mtf.geometry import EdgeGeometry

__all__ = ["SpectralPlan", "EdgeFit", "fit_edge_plan", "plan_from_arrays"]

_F64 = torch.float64
_COARSE_SIGMA_PX = 1.5  # the exact fit's pre-smoothing (cv2.GaussianBlur, sigma 1.5, replicate border)
_COARSE_KSIZE = 13  # OpenCV's kernel size for that sigma on float images: round(8 sigma + 1) | 1


# ---------------------------------------------------------------------------------------------
# The sampling plan the differentiable spectrum consumes
# ---------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class SpectralPlan:
    """Batched bins, empty-bin fill, phase correction and window of ``B`` ROIs (padded to ``N`` bins).

    Attributes:
        n_bins: ``N``, the common (padded) number of ESF bins per item.
        bin_px: bin width along the normal, pixels.
        index: ``(B*H*W,)`` flat bin (``b * N + bin``, int32) of every pixel, in the image's own
            layout (row-major, not transposed).
        counts: ``(B, N)`` pixels per bin, at least 1 (float64).
        left, right: ``(B*N,)`` flat bins an empty bin interpolates between.
        weight_left: ``(B*N,)`` weight of ``left`` (float64).
        shift: ``(B, N - 2)`` in-bin phase correction of the inner bins (0 past each item's end).
        window: ``(B, N - 2)`` LSF window at the LSF samples (0 past each item's end).
        box_px: ``(B,)`` width of the equivalent box of the in-bin phase spread, pixels.
        item_bins: ``(B,)`` each item's own number of bins (int64).
    """

    n_bins: int
    bin_px: float
    index: torch.Tensor
    counts: torch.Tensor
    left: torch.Tensor
    right: torch.Tensor
    weight_left: torch.Tensor
    shift: torch.Tensor
    window: torch.Tensor
    box_px: torch.Tensor
    item_bins: torch.Tensor

    @property
    def batch(self) -> int:
        return int(self.counts.shape[0])

    def repeat(self, batch: int) -> "SpectralPlan":
        """The plan of a one-item batch, repeated for ``batch`` items (one geometry for all)."""
        if self.batch != 1:
            raise ValueError(f"SpectralPlan.repeat(): only a one-item plan repeats; this one has {self.batch}.")
        n = self.n_bins
        off = torch.arange(batch, device=self.index.device) * n
        return SpectralPlan(
            n, self.bin_px,
            (self.index[None, :] + off[:, None].to(self.index.dtype)).reshape(-1),
            self.counts.expand(batch, -1),
            (self.left[None, :] + off[:, None]).reshape(-1),
            (self.right[None, :] + off[:, None]).reshape(-1),
            self.weight_left.repeat(batch),
            self.shift.expand(batch, -1),
            self.window.expand(batch, -1),
            self.box_px.expand(batch),
            self.item_bins.expand(batch),
        )


def plan_from_arrays(items: list[dict], n_bins: int, bin_px: float, device: torch.device) -> SpectralPlan:
    """Assemble a :class:`SpectralPlan` from per-item tensors of each item's own length.

    Each item dict holds ``index`` (``(H*W,)`` local bins in the image's layout), ``counts``,
    ``left``, ``right``, ``weight_left`` (``(n_b,)``), ``shift`` and ``window`` (``(n_b - 2,)``),
    ``box_px`` (scalar) and ``n_b``; shorter items are padded to ``n_bins`` with inert bins.
    """
    idx, cnt, lf, rt, wl, sh, win, box, nb = [], [], [], [], [], [], [], [], []
    ar = torch.arange(n_bins, device=device)
    for i, it in enumerate(items):
        n_b = int(it["n_b"])
        off = i * n_bins
        idx.append((it["index"].to(device) + off).to(torch.int32))
        c = torch.ones(n_bins, dtype=_F64, device=device)
        c[:n_b] = it["counts"].to(device=device, dtype=_F64).clamp(min=1.0)
        cnt.append(c)
        left = ar.clone()
        right = ar.clone()
        w = torch.ones(n_bins, dtype=_F64, device=device)
        left[:n_b] = it["left"].to(device)
        right[:n_b] = it["right"].to(device)
        w[:n_b] = it["weight_left"].to(device=device, dtype=_F64)
        lf.append(left + off)
        rt.append(right + off)
        wl.append(w)
        s = torch.zeros(n_bins - 2, dtype=_F64, device=device)
        s[: n_b - 2] = it["shift"].to(device=device, dtype=_F64)
        sh.append(s)
        ww = torch.zeros(n_bins - 2, dtype=_F64, device=device)
        ww[: n_b - 2] = it["window"].to(device=device, dtype=_F64)
        win.append(ww)
        box.append(torch.as_tensor(it["box_px"], dtype=_F64, device=device).reshape(()))
        nb.append(n_b)
    return SpectralPlan(
        n_bins, bin_px, torch.cat(idx), torch.stack(cnt), torch.cat(lf), torch.cat(rt), torch.cat(wl),
        torch.stack(sh), torch.stack(win), torch.stack(box), torch.as_tensor(nb, device=device),
    )


# ---------------------------------------------------------------------------------------------
# The fit's result
# ---------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class EdgeFit:
    """The torch fit of a batch: per-item geometry tensors and the :class:`SpectralPlan`.

    Attributes (``(B,)`` float64 unless said; lengths in pixels of the ROI):
        shape: ``(H, W)`` of every ROI as given.
        oversampling: bins per pixel along the normal.
        transposed: ``(B,)`` bool, near-horizontal edges (analysed on the transpose).
        polarity: +1 dark to bright along the analysed frame's +x, else -1.
        coefficients: ``(B, fit_order + 1)`` edge polynomial ``x_e(t)``.
        row_center, row_scale: ``t = (r - row_center) / row_scale``.
        bin_origin_px, window_center_px, noise_std: as in :class:`EdgeGeometry`.
        window_flat_px, window_taper_px: ``(B, 2)`` (left, right).
        plan: the sampling plan of the spectrum.
    """

    shape: tuple[int, int]
    oversampling: int
    transposed: torch.Tensor
    polarity: torch.Tensor
    coefficients: torch.Tensor
    row_center: torch.Tensor
    row_scale: torch.Tensor
    bin_origin_px: torch.Tensor
    window_center_px: torch.Tensor
    window_flat_px: torch.Tensor
    window_taper_px: torch.Tensor
    noise_std: torch.Tensor
    plan: SpectralPlan

    def geometries(self) -> tuple[EdgeGeometry, ...]:
        """The fit as one :class:`EdgeGeometry` per item (reads the values to the host)."""
        vals = torch.cat([
            self.transposed.to(_F64)[:, None], self.polarity[:, None], self.row_center[:, None],
            self.row_scale[:, None], self.bin_origin_px[:, None], self.plan.item_bins.to(_F64)[:, None],
            self.window_center_px[:, None], self.window_flat_px, self.window_taper_px, self.noise_std[:, None],
            self.coefficients,
        ], dim=1).cpu().tolist()
        out = []
        for v in vals:
            out.append(EdgeGeometry(
                shape=self.shape, transposed=bool(v[0]), polarity=float(v[1]), coefficients=tuple(v[12:]),
                row_center=v[2], row_scale=v[3], oversampling=self.oversampling, bin_origin_px=v[4],
                n_bins=int(v[5]), window_center_px=v[6], window_flat_px=(v[7], v[8]),
                window_taper_px=(v[9], v[10]), noise_std=v[11],
            ))
        return tuple(out)


# ---------------------------------------------------------------------------------------------
# Batched helpers (each mirrors its NumPy counterpart in airr.mtf.geometry)
# ---------------------------------------------------------------------------------------------


def _take(a: torch.Tensor, i: torch.Tensor) -> torch.Tensor:
    """``a[b, i[b, ...]]`` along the last axis."""
    return torch.gather(a, -1, i)


_SMOOTHING_CACHE: LRUCache[tuple[torch.Tensor, torch.Tensor]] = LRUCache(8)


def _smoothing_matrices(h: int, w: int, device: torch.device) -> tuple[torch.Tensor, torch.Tensor]:
    """``(h, h)`` and ``(w, w - 2)`` float32 matrices of the coarse smoothing and row derivative.

    kornia's 13-tap Gaussian kernel (sigma 1.5 px: the kernel OpenCV builds for the exact fit)
    with the replicate border folded in: ``(Sy @ x)[i] = sum_k g[k] x[clamp(i + k - 6)]`` down
    the columns; ``Sx`` does the same along the rows and then the central difference
    ``(s[j + 1] - s[j - 1]) / 2`` of columns ``1 .. w - 2``. Built in float64, cached per shape.
    """
    key = (h, w, str(device))
    hit = _SMOOTHING_CACHE.get(key)
    if hit is None:
        g = kornia.filters.get_gaussian_kernel1d(_COARSE_KSIZE, torch.tensor([[_COARSE_SIGMA_PX]], dtype=_F64))[0]
        r = _COARSE_KSIZE // 2

        def blur(n: int) -> torch.Tensor:  # (n, n): output i from inputs clamp(i + k - r)
            m = torch.zeros(n, n, dtype=_F64)
            rows = torch.arange(n)
            for k in range(_COARSE_KSIZE):
                m.index_put_((rows, (rows + k - r).clamp(0, n - 1)), g[k].expand(n), accumulate=True)
            return m

        sy = blur(h)
        bx = blur(w)
        sx = 0.5 * (bx[2:] - bx[:-2]).T  # (w, w - 2): input column -> derivative at columns 1 .. w - 2
        hit = (sy.to(device=device, dtype=torch.float32), sx.contiguous().to(device=device, dtype=torch.float32))
        _SMOOTHING_CACHE.put(key, hit)
    return hit


def _smooth_row_derivative(img: torch.Tensor, sign: torch.Tensor, img32: torch.Tensor | None = None) -> torch.Tensor:
    """``(B, h, w - 2)`` row derivative (columns 1 .. w - 2) of ``sign`` times the image smoothed as the exact fit does.

    The exact fit blurs with OpenCV's Gaussian (sigma 1.5 px, 13 taps, replicate border) and
    takes the central difference. Here the same kernel (kornia's) with the border and the
    difference folded into two banded matrices (:func:`_smoothing_matrices`): ``Sy @ x @ Sx``,
    two float32 products per item. A one-channel convolution (kornia's ``gaussian_blur2d``) and a
    product in the Fourier domain give the same values and were both slower on a CPU
    (docs/benchmarks.md, "The surrogate's edge fit: choices measured"). The coarse edge only centres
    the centroid passes, which contract its error about 20-fold each, so float32 suffices.
    """
    b, h, w = img.shape
    sy, sx = _smoothing_matrices(h, w, img.device)
    # float32 times the sign (+-1: exact); from ``img32``, the caller's float32 pixels where it has
    # them (the same values: float32 -> float64 -> float32 is exact), else the float32 copy and
    # then the sign in place (a mixed-dtype multiply into float32 is the slow path)
    x = _scratch("x32", (b, h, w), torch.float32, img.device)
    sign32 = sign.to(torch.float32)[:, None, None]
    x = torch.mul(img32, sign32, out=x) if img32 is not None else x.copy_(img).mul_(sign32)
    xs = torch.mm(x.view(b * h, w), sx, out=_scratch("xs", (b * h, w - 2), torch.float32, img.device))
    return torch.matmul(sy, xs.view(b, h, w - 2), out=_scratch("sd", (b, h, w - 2), torch.float32, img.device))


def _robust_polyfit(v: torch.Tensor, x: torch.Tensor, w: torch.Tensor, floor_px: float, passes: int) -> torch.Tensor:
    """Batched :func:`airr.mtf.geometry._robust_polyfit`: ``(B, p)`` coefficients.

    ``v`` is the ``(h, p)`` Vandermonde matrix, ``x`` and ``w`` ``(B, h)`` (``w >= 0``). Every
    tensor here is small, so the cost is the number of torch calls: the normal equations are
    two plain products (a batched ``(B, p, h) @ (h, p)`` cost 5x), one batched solve per pass
    and a singular system is checked once, after the last pass.
    """
    p = v.shape[1]
    vv = (v[:, :, None] * v[:, None, :]).view(v.shape[0], p * p)  # (h, p^2): the normal matrix per unit weight
    vt = v.T
    pos = w > 0
    wk = w  # the first pass keeps every positive weight: w * pos is w
    bad = None
    for it in range(passes + 1):
        coef, info = torch.linalg.solve_ex((wk @ vv).view(-1, p, p), (wk * x) @ v)
        bad = info if bad is None else bad.bitwise_or_(info)
        if it == passes:
            break
        res = (x - coef @ vt).abs_()
        keep = pos if it == 0 else keep
        srt = torch.sort(torch.where(keep, res, torch.inf), dim=1).values
        mad = srt.gather(1, keep.sum(1, keepdim=True) // 2)  # the upper median, as np.partition
        keep = (res <= mad.mul_(4.0 * 1.4826).clamp_(min=floor_px)).logical_and_(pos)
        few = keep.sum(1, keepdim=True) < p + 1  # too few left: keep every positive weight
        keep = torch.where(few, pos, keep)
        wk = w * keep
    if bool(bad.any()):
        raise ValueError("no edge found: the per-row edge locations carry no weight (is the ROI uniform?)")
    return coef


def _polyval(coef: torch.Tensor, t: torch.Tensor) -> torch.Tensor:
    """``(B, h)`` ``sum_k coef[:, k] t^k`` by Horner's rule (the exact's ``edge_columns``)."""
    out = coef[:, -1:].expand(-1, t.numel())
    for k in range(coef.shape[1] - 2, -1, -1):
        out = out * t[None, :] + coef[:, k: k + 1]
    return out


def _row_lines(coef: torch.Tensor, polarity: torch.Tensor, t: torch.Tensor,
               row_scale: float) -> tuple[torch.Tensor, torch.Tensor]:
    """Per-row ``(B, h)`` slope and offset of the signed normal distance ``d = A j + B`` (px).

    The exact's ``normal_distances``, ``polarity (j - x_e(r)) cos(atan(dx_e/dr))``, is linear
    in the column ``j`` on every row; one fused multiply-add per pixel then gives it (equal
    to rounding).
    """
    p = coef.shape[1]
    slope = torch.zeros(coef.shape[0], t.numel(), dtype=_F64, device=coef.device)
    for k in range(p - 1, 0, -1):
        slope = slope * t[None, :] + k * coef[:, k: k + 1]
    a = polarity[:, None] / torch.sqrt(1.0 + (slope / row_scale) ** 2)
    return a, -a * _polyval(coef, t)


_ARANGE_CACHE: LRUCache[torch.Tensor] = LRUCache(32)
_SCRATCH_MAX_BYTES = 64 * 2**20  # all buffers together; a larger temporary is allocated afresh
_SCRATCH: LRUCache[torch.Tensor] = LRUCache(_SCRATCH_MAX_BYTES, weight=lambda t: t.nbytes)


def _scratch(tag: str, shape: tuple[int, ...], dtype: torch.dtype, device: torch.device) -> torch.Tensor:
    """A reused buffer for a large temporary that never leaves the fit (per thread and shape).

    A fresh multi-megabyte temporary per call costs page faults: glibc returns freed large
    blocks to the system, and touching the next one faults its pages in again
    (docs/benchmarks.md, "The surrogate's edge fit: choices measured"). Only tensors that die inside
    one fit may live here. CPU only, at most 64 MB in all (oldest evicted first), and a buffer
    over 8 MB is not kept.
    """
    nbytes = math.prod(shape) * torch.empty((), dtype=dtype).element_size()
    if torch.device(device).type != "cpu" or nbytes > _SCRATCH_MAX_BYTES // 8:
        return torch.empty(shape, dtype=dtype, device=device)  # (CUDA's caching allocator reuses blocks itself)
    key = (tag, tuple(shape), dtype, str(device), threading.get_ident())
    hit = _SCRATCH.get(key)
    if hit is None:
        with torch.inference_mode(False):  # a normal tensor: usable inside and outside inference mode
            hit = torch.empty(shape, dtype=dtype, device=device)
        _SCRATCH.put(key, hit)
    return hit


def _cached_constant(key: tuple, make) -> torch.Tensor:
    """``make()`` computed once per ``key`` (a constant tensor the fit reads, never writes; at most 32 kept)."""
    return _ARANGE_CACHE.get_or_build(key, make)


def _columns(w: int, device: torch.device) -> torch.Tensor:
    """``(w,)`` float64 column numbers ``0 .. w - 1`` (cached per length and device)."""
    return _cached_constant(("cols", w, str(device)), lambda: torch.arange(w, dtype=_F64, device=device))


def _moments(n: int, device: torch.device) -> torch.Tensor:
    """``(n, 2)`` float64 columns ``1`` and ``k = 0 .. n - 1`` (cached)."""
    return _cached_constant(
        ("moments", n, str(device)),
        lambda: torch.stack([torch.ones(n, dtype=_F64), torch.arange(n, dtype=_F64)], 1).to(device),
    )


def _item_offsets(bsz: int, n: int, device: torch.device) -> torch.Tensor:
    """``(B, 1)`` float64 ``b * n``: each item's first flat bin."""
    return (_columns(bsz, device) * n)[:, None]


@dataclass
class _Bins:
    """Per-item bins of the pixels' normal distances (local bin numbers, padded to ``n``)."""

    origin: torch.Tensor  # (B,) lower boundary of bin 0, px
    n_b: torch.Tensor  # (B,) bins of each item
    n: int  # the padded length (the widest item's)
    y_flat: torch.Tensor  # (B, h*w) distance from the origin in bins, plus base
    base: torch.Tensor  # (B, 1) float64 b * n, each item's first flat bin
    flat: torch.Tensor  # (B*h*w,) int32: b * n + bin
    counts: torch.Tensor  # (B, n) float64
    sums: torch.Tensor  # (B, n) sum of the values in each bin


def _linear_bins(a: torch.Tensor, b: torch.Tensor, w: int, values: torch.Tensor, bin_px: float,
                 keep: bool = False) -> _Bins:
    """Bins of width ``bin_px`` of ``d = a j + b`` (``(B, h)`` rows), as the exact's ``_bin_index``.

    ``origin = floor(min d / bin) bin`` and ``n_b = floor((max d - origin) / bin) + 1``; every
    pixel's distance from the origin is at least 0 up to rounding, so truncation is the floor.
    With ``keep`` (the final bins) ``flat`` is a fresh normal tensor, the plan's index;
    otherwise it lives in a reused buffer and dies with the fit.
    """
    bsz, h = a.shape
    dev = a.device
    ends = torch.minimum(b, a * (w - 1) + b)  # d is least at the first or the last column
    origin = torch.floor(ends.amin(1) / bin_px) * bin_px
    slope = (a / bin_px)[:, :, None]
    offset = ((b - origin[:, None]) / bin_px)[:, :, None]
    cols = _columns(w, dev)
    # y = offset + slope j: one fused pass (a (B, h, 2) @ (2, w) product cost 3x that); y is
    # linear along each row, so its largest value is at the first or the last column
    # the padded length from the row ends (y is linear along each row), plus one spare bin so
    # that a pixel whose full-pass value rounds differently (an ulp) cannot reach the next item
    ends = torch.addcmul(offset, slope, cols[[0, -1]])
    n = int(ends.amax()) + 2
    base = _item_offsets(bsz, n, dev)  # (B, 1)
    # y + b * n in one fused pass (a (B, h, 2) @ (2, w) product for y cost 3x that); integers
    # below 2^53 add exactly and the fraction keeps ~1e-12 bins. To int32: converting float64
    # to int64 took 4x longer on this CPU (no vector instruction).
    y_flat = torch.addcmul(offset + base[:, :, None], slope, cols,
                           out=_scratch("y", (bsz, h, w), _F64, dev)).view(bsz, -1)  # (dies with the fit)
    if keep:  # the final bins: the plan's index as they are, a fresh normal tensor
        with torch.inference_mode(False):
            flat = y_flat.to(torch.int32).view(-1)
    else:  # (truncation, as .to(); into a reused buffer: these bins die with the fit)
        flat = _scratch("bins", tuple(y_flat.shape), torch.int32, dev).copy_(y_flat).view(-1)
    # n_b = floor(max y) + 1 from the int32 bins (half the bytes of y): y - b n is exact for y
    # >= b n (both are multiples of y's ulp), so the truncation commutes with removing b n
    n_b = (flat.view(bsz, -1).amax(1) - base[:, 0].to(torch.int32)).to(torch.int64) + 1
    counts = torch.bincount(flat, minlength=bsz * n).view(bsz, n).to(_F64)
    # (a weighted bincount sums in the same order as index_add_, and faster)
    sums = torch.bincount(flat, weights=values.reshape(-1), minlength=bsz * n).view(bsz, n)
    return _Bins(origin, n_b, n, y_flat, base, flat, counts, sums)


def _fill(counts: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
    """Batched :func:`airr.mtf.geometry._fill_plan` on ``(B, N)`` counts: local left, right, weight."""
    n = counts.shape[1]
    k = torch.arange(n, device=counts.device).expand_as(counts)
    full = counts > 0
    before = torch.cummax(torch.where(full, k, -1), dim=1).values  # last full bin <= k (-1: none)
    after = torch.flip(torch.cummin(torch.flip(torch.where(full, k, n), [1]), dim=1).values, [1])  # n: none
    left = torch.where(before >= 0, before, after)
    right = torch.where(after < n, after, left)
    span = (right - left).to(_F64)
    wl = torch.where(span > 0, (right - k).to(_F64) / torch.where(span > 0, span, 1.0), 1.0)
    return left, right, wl


def _filled(values: torch.Tensor, left: torch.Tensor, right: torch.Tensor, wl: torch.Tensor) -> torch.Tensor:
    return wl * _take(values, left) + (1.0 - wl) * _take(values, right)


def _rise_width(centres: torch.Tensor, esf: torch.Tensor, n_b: torch.Tensor) -> torch.Tensor:
    """Batched 10-90 % rise of :func:`airr.mtf.geometry._rise_width` (NaN where the ESF does not rise)."""
    n = esf.shape[1]
    ar = torch.arange(n, device=esf.device)
    valid = ar[None, :] < n_b[:, None]
    k = torch.clamp(n_b // 8, min=2)
    lo = torch.where(ar[None, :] < k[:, None], esf, 0.0).sum(1) / k
    hi = torch.where(valid & (ar[None, :] >= (n_b - k)[:, None]), esf, 0.0).sum(1) / k
    z = (esf - lo[:, None]) / (hi - lo)[:, None]
    i10 = ((z >= 0.1) & valid).to(torch.int8).argmax(1)
    last = torch.where((z <= 0.9) & valid, ar[None, :], -1).amax(1)
    i90 = torch.where(last >= 0, last, n_b - 1)
    rise = torch.clamp(_take(centres, i90[:, None])[:, 0] - _take(centres, i10[:, None])[:, 0], min=0.0)
    return torch.where(hi > lo, rise, torch.nan)


def _row_centroids(img: torch.Tensor, polarity: torch.Tensor, centre: torch.Tensor, half: torch.Tensor,
                   band: int) -> tuple[torch.Tensor, torch.Tensor]:
    """Batched :func:`airr.mtf.geometry._row_centroids` over a band of ``band`` columns per row.

    The row derivative ``polarity (x[j + 1] - x[j - 1]) / 2`` is formed inside the band only,
    and its Hann weight ``cos^2(pi u / 2) = (1 + cos(pi u)) / 2``; the constant factors are
    applied to the row sums. The band is the widest item's; beyond an item's own half-width
    the weight is ``cos^2(pi/2)`` (about 4e-33), so the result is the exact's to rounding.
    """
    n = img.shape[-1] - 2  # derivative columns 1 .. w - 2
    m = (band - 1) // 2
    width = min(2 * m + 1, n)
    start = torch.clamp(torch.round(centre).to(torch.int64) - 1 - m, min=0, max=max(n - 2 * m - 1, 0))
    bsz, h = start.shape
    # each row's band, gathered from the row's sliding windows (a view) by one start per row (an
    # expanded index: no index tensor of the band's size) into a reused buffer
    windows = img.unfold(2, width + 2, 1).view(bsz * h, -1, width + 2)
    ext = torch.gather(windows, 1, start.view(-1, 1, 1).expand(-1, 1, width + 2),
                       out=_scratch("band", (bsz * h, 1, width + 2), _F64, img.device)).view(bsz, h, width + 2)
    diff = torch.sub(ext[:, :, 2:], ext[:, :, :-2], out=_scratch("diff", (bsz, h, width), _F64, img.device))
    first = start.to(_F64) + 1.0  # the column of the band's first derivative sample
    step = (math.pi / half)[:, None, None]
    k = _columns(width, img.device)
    u = torch.addcmul(((first - centre) * step[:, :, 0])[:, :, None], step, k,
                      out=_scratch("u", (bsz, h, width), _F64, img.device)).clamp_(-math.pi, math.pi)
    wgt = diff.addcmul_(u.cos_(), diff)  # (1 + cos(pi u)) * diff, in place
    scale = (0.25 * polarity)[:, None]
    sums = (wgt.view(-1, width) @ _moments(width, img.device)).view(bsz, h, 2)  # sum w and sum k w in one pass
    m0 = sums[:, :, 0] * scale
    m1 = first * m0 + sums[:, :, 1] * scale
    c = torch.where(m0 > 0, m1 / torch.where(m0 > 0, m0, 1.0), centre)
    return c, torch.clamp(m0, min=0.0)


def _median(vals: torch.Tensor, ok: torch.Tensor) -> torch.Tensor:
    """``np.median`` of ``vals[b][ok[b]]`` per row (the mean of the two middle values)."""
    srt = torch.sort(torch.where(ok, vals, torch.inf), dim=1).values
    m = ok.sum(1)
    lo = _take(srt, ((m - 1) // 2).clamp(min=0)[:, None])[:, 0]
    hi = _take(srt, (m // 2)[:, None])[:, 0]
    return 0.5 * (lo + hi)


_LSF_KERNEL_CACHE: LRUCache[tuple[torch.Tensor, float]] = LRUCache(8)


def _lsf_kernel(oversampling: int, device: torch.device) -> tuple[torch.Tensor, float]:
    """kornia's Gaussian kernel of sigma ``oversampling`` samples (``ceil(4 sigma)`` taps a side)
    and the norm of its central difference (cached: building it cost more than using it)."""
    key = (oversampling, str(device))
    hit = _LSF_KERNEL_CACHE.get(key)
    if hit is None:
        s = float(oversampling)
        r = int(math.ceil(4 * s))
        g = kornia.filters.get_gaussian_kernel1d(2 * r + 1, torch.tensor([[s]], dtype=_F64, device=device))[0]
        kern = 0.5 * (F.pad(g, (0, 2)) - F.pad(g, (2, 0)))  # g convolved with the central difference
        hit = (g, float(torch.linalg.vector_norm(kern)))
        _LSF_KERNEL_CACHE.put(key, hit)
    return hit


def _window_extent(lsf: torch.Tensor, pos: torch.Tensor, valid: torch.Tensor, counts: torch.Tensor,
                   cvalid: torch.Tensor, noise: torch.Tensor, oversampling: int):
    """Batched :func:`airr.mtf.geometry._window_extent`: ``(left, right)`` extent, pixels.

    The LSF is smoothed by kornia's Gaussian kernel (sigma 1 px = ``oversampling`` samples)
    with a zero border, the exact's ``np.convolve(..., mode="same")``, as one product with the
    sliding windows. (kornia's ``gaussian_blur2d`` on the ``(B, 1, 1, N)`` LSF gives the same
    values, with a 1-tap pass over the other axis that costs more than the product.)
    """
    g, kern_norm = _lsf_kernel(oversampling, lsf.device)
    r = (g.numel() - 1) // 2
    ls = F.pad(torch.where(valid, lsf, 0.0), (r, r)).unfold(1, 2 * r + 1, 1) @ g
    n_med = torch.clamp(_median(counts, cvalid & (counts > 0)), min=1.0)
    ls_v = torch.where(valid, ls, -torch.inf)
    ls_max, pk = ls_v.max(1)
    thr = torch.maximum(3.0 * kern_norm * noise / torch.sqrt(n_med), 1e-9 * ls_max)
    ar = torch.arange(ls.shape[1], device=ls.device)[None, :]
    below = (ls < thr[:, None]) & valid
    size = valid.sum(1)
    right = torch.where(below & (ar >= pk[:, None]), ar, ls.shape[1]).amin(1)
    left = torch.where(below & (ar <= pk[:, None]), ar, -1).amax(1)
    ir = torch.where(right < ls.shape[1], right, size - 1)
    il = torch.where(left >= 0, left, 0)
    return _take(pos, il[:, None])[:, 0], _take(pos, ir[:, None])[:, 0]


def _window_weights(positions: torch.Tensor, centre: torch.Tensor, flat: torch.Tensor,
                    taper: torch.Tensor) -> torch.Tensor:
    """Batched :func:`airr.mtf.geometry.window_weights` at ``(B, N)`` positions."""
    u = positions - centre[:, None]
    out = torch.ones_like(u)
    for side, sign in ((0, -1.0), (1, 1.0)):
        fl, tp = flat[:, side: side + 1], taper[:, side: side + 1]
        beyond = sign * u - fl
        sel = (sign * u > 0) & (beyond > 0)
        val = torch.where(beyond < tp, 0.5 * (1.0 + torch.cos(math.pi * beyond / torch.clamp(tp, min=1e-12))), 0.0)
        val = torch.where(tp > 0, val, 0.0)
        out = torch.where(sel, val, out)
    return out


# ---------------------------------------------------------------------------------------------
# The fit
# ---------------------------------------------------------------------------------------------


def _fit_group(img: torch.Tensor, oversampling: int, fit_order: int, window: str,
               img32: torch.Tensor | None = None) -> dict:
    """Fit a batch of analysed-frame ROIs ``(B, h, w)`` (float64, one orientation; ``img32``: the
    same pixels as the caller's float32 tensor, if it has one)."""
    bsz, h, w = img.shape
    dev = img.device
    rows = torch.arange(h, dtype=_F64, device=dev)
    # polarity: the sign of the summed central differences, which telescope to the row ends
    tele = img[:, :, -1] + img[:, :, -2] - img[:, :, 0] - img[:, :, 1]
    polarity = torch.where(0.5 * tele.sum(1) >= 0, 1.0, -1.0).to(_F64)

    # Pass 0: coarse per-row edge at the peak of the smoothed derivative.
    sd = _smooth_row_derivative(img, polarity, img32)
    sd[:, :, :2] = -torch.inf
    sd[:, :, -2:] = -torch.inf
    n = sd.shape[-1]
    kk = torch.clamp(sd.max(-1).indices, 1, n - 2)[..., None]  # (the first maximum; faster than argmax here)
    a, b, c = (_take(sd, kk + o)[..., 0].to(_F64) for o in (-1, 0, 1))
    den = a - 2 * b + c
    ok = torch.isfinite(den) & (den < 0)
    sub = torch.where(ok, 0.5 * (a - c) / torch.where(ok, den, -1.0), 0.0)
    sub = torch.where(torch.isfinite(sub), sub, 0.0)
    peak = (kk[..., 0] + 1).to(_F64) + torch.clamp(sub, -1.0, 1.0)
    row_center = (h - 1) / 2.0
    row_scale = max((h - 1) / 2.0, 1.0)
    t = (rows - row_center) / row_scale
    v1 = t[:, None] ** torch.arange(2, device=dev)[None, :]
    vn = t[:, None] ** torch.arange(fit_order + 1, device=dev)[None, :]
    coef = _robust_polyfit(v1, peak, torch.ones_like(peak), floor_px=1.0, passes=2)
    if fit_order > 1:
        coef = torch.cat([coef, coef.new_zeros(bsz, fit_order - 1)], dim=1)

    # Width of the edge from a coarse ESF (0.5 px bins), to size the centroid window.
    values = img.reshape(bsz, -1)
    cb = _linear_bins(*_row_lines(coef, polarity, t, row_scale), w, values, 0.5)
    cen0 = cb.origin[:, None] + (torch.arange(cb.n, device=dev, dtype=_F64) + 0.5) * 0.5
    esf0 = _filled(cb.sums / torch.clamp(cb.counts, min=1.0), *_fill(cb.counts))
    rise = _rise_width(cen0, esf0, cb.n_b)
    rise = torch.where(torch.isfinite(rise), rise, 4.0)
    half = torch.clamp(2.5 * rise + 3.0, min=4.0, max=0.45 * w)

    band = 2 * int(math.ceil(float(half.max()))) + 1
    for _ in range(2):
        cents, weights = _row_centroids(img, polarity, _polyval(coef, t), half, band)
        coef = _robust_polyfit(vn, cents, weights, floor_px=0.1, passes=1)

    # Final bins, their fill and phase corrections, the ESF.
    bin_px = 1.0 / oversampling
    fb = _linear_bins(*_row_lines(coef, polarity, t, row_scale), w, values, bin_px, keep=True)
    nn, n_b, cnt = fb.n, fb.n_b, fb.counts
    ar = torch.arange(nn, device=dev)
    centres = fb.origin[:, None] + (ar.to(_F64) + 0.5) * bin_px
    left, right, wl = _fill(cnt)
    safe = torch.clamp(cnt, min=1.0)
    frac = torch.frac(fb.y_flat, out=_scratch("frac", fb.y_flat.shape, _F64, dev))  # each pixel's offset from its bin's lower boundary, in bins
    fsum = torch.bincount(fb.flat, weights=frac.view(-1), minlength=bsz * nn).view(bsz, nn)
    mean_pos = torch.where(cnt > 0, fb.origin[:, None] + (ar.to(_F64) + fsum / safe) * bin_px, centres)
    inner = (ar[1:-1] < (n_b - 1)[:, None])  # bins 1 .. n_b - 2 of each item
    shift = torch.where(inner, (centres[:, 1:-1] - mean_pos[:, 1:-1]) / (mean_pos[:, 2:] - mean_pos[:, :-2]), 0.0)
    # the spread of the samples about their bin means: sum (f - mean f)^2 = sum f^2 - sum_bins (sum f)^2 / n
    spread = torch.linalg.vector_norm(frac, dim=1) ** 2 - (fsum * fsum / safe).sum(1)
    box = torch.sqrt(12.0 * torch.clamp(spread, min=0.0) / frac.shape[1]) * bin_px
    e = _filled(fb.sums / safe, left, right, wl)
    esf = torch.cat([e[:, :1], e[:, 1:-1] + shift * (e[:, 2:] - e[:, :-2]), e[:, -1:]], dim=1)

    # Noise: robust spread of every fourth pixel about the interpolated ESF.
    # (in place where a temporary dies: the same operations, four fewer large allocations)
    pos = fb.y_flat[:, ::4] - (fb.base + 0.5)
    i32 = pos.to(torch.int32)  # truncation: floor clipped at 0
    torch.minimum(i32, (n_b - 2).to(torch.int32)[:, None], out=i32)
    ii = i32.long()
    e0 = _take(esf, ii)
    e1 = _take(esf, ii.add_(1)).sub_(e0)
    resid = torch.sub(values[:, ::4], e0.addcmul_(pos.sub_(i32), e1), out=e1).abs_()
    m = resid.shape[1]  # the upper median (np.partition at m // 2): the least of the m - m // 2 largest
    noise = 1.4826 * torch.topk(resid, m - m // 2, dim=1, sorted=False).values.amin(1)

    # Window centre: the LSF centroid within the edge region; then its extent.
    lsf = 0.5 * (esf[:, 2:] - esf[:, :-2])
    lcent = centres[:, 1:-1]
    lvalid = ar[None, : nn - 2] < (n_b - 2)[:, None]
    pk = torch.where(lvalid, lsf, -torch.inf).argmax(1)
    lpk = _take(lcent, pk[:, None])[:, 0]
    sel = lvalid & ((lcent - lpk[:, None]).abs() <= half[:, None])
    wpos = torch.where(sel, torch.clamp(lsf, min=0.0), 0.0)
    wsum = wpos.sum(1)
    wc = torch.where(wsum > 0, (wpos * lcent).sum(1) / torch.where(wsum > 0, wsum, 1.0), lpk)
    span_l = wc - lcent[:, 0]
    span_r = _take(lcent, (n_b - 3)[:, None])[:, 0] - wc
    if window == "none":
        flat_px = torch.stack([span_l + 1.0, span_r + 1.0], 1)
        taper_px = torch.zeros_like(flat_px)
    elif window == "hann":
        hw = torch.minimum(span_l, span_r)
        flat_px = torch.zeros(bsz, 2, dtype=_F64, device=dev)
        taper_px = torch.stack([hw, hw], 1)
    else:
        cvalid = ar[None, :] < n_b[:, None]
        ext_l, ext_r = _window_extent(lsf, lcent, lvalid, cnt, cvalid, noise, oversampling)
        fl = torch.minimum(1.5 * (wc - ext_l) + 2.0, span_l)
        fr = torch.minimum(1.5 * (ext_r - wc) + 2.0, span_r)
        flat_px = torch.stack([fl, fr], 1)
        taper_px = torch.clamp(0.5 * flat_px, min=1.0)
    win = torch.where(lvalid, _window_weights(lcent, wc, flat_px, taper_px), 0.0)
    return dict(
        polarity=polarity, coefficients=coef, row_center=torch.full_like(wc, row_center),
        row_scale=torch.full_like(wc, row_scale), bin_origin_px=fb.origin, window_center_px=wc,
        window_flat_px=flat_px, window_taper_px=taper_px, noise_std=noise,
        # plan pieces, local to each item (padded to this group's nn)
        flat=fb.flat, n_b=n_b, nn=nn, counts=cnt, left=left, right=right, weight_left=wl,
        shift=shift, window=win, box_px=box,
    )


def _pad_last(x: torch.Tensor, n: int, value) -> torch.Tensor:
    return F.pad(x, (0, n - x.shape[-1]), value=value) if x.shape[-1] < n else x


def fit_edge_plan(image: torch.Tensor, *, oversampling: int = 4, fit_order: int = 1, window: str = "auto") -> EdgeFit:
    """Fit the edge of every ROI of a ``(B, H, W)`` batch in torch (detached, float64).

    The exact fit's steps on every item (module docstring), on the batch's device; items of
    either orientation may be mixed. Inputs are assumed checked (finite, not constant, at
    least 16 px a side, ``oversampling``, ``fit_order`` and ``window`` valid).

    The fit runs in ``torch.inference_mode``: it is detached anyway, and its ~800 small torch
    calls each skip the autograd dispatch there. The plan's tensors, which the spectrum's autograd graph saves, are cloned out
    of it as normal tensors; the per-item geometry tensors of the result are inference
    tensors (read them; do not feed them to autograd).

    Args:
        image: ``(B, H, W)`` floating tensor (read detached).
        oversampling: ESF bins per pixel along the normal.
        fit_order: polynomial order of the edge.
        window: ``"auto"``, ``"none"`` or ``"hann"`` (see :func:`airr.slanted_edge_mtf`).

    Returns:
        :class:`EdgeFit` with the batch's :class:`SpectralPlan` (normal tensors).

    Raises:
        ValueError: when an item's per-row edge locations carry no weight (no edge).
    """
    threads = torch_threads(FIT_THREADS) if image.device.type == "cpu" else contextlib.nullcontext()
    with torch.inference_mode(), threads:
        fit = _fit_edge_plan(image, oversampling, fit_order, window)
    plan = fit.plan
    return dataclasses.replace(fit, plan=SpectralPlan(
        plan.n_bins, plan.bin_px, *(_normal(getattr(plan, k)) for k in (
            "index", "counts", "left", "right", "weight_left", "shift", "window", "box_px", "item_bins"))))


#: torch intra-op threads of the edge fit on a CPU: its ~800 calls on small tensors pay more
#: for a second thread's hand-off than they gain (docs/benchmarks.md, "mtf_*"); the caller's
#: count is put back after the fit, and the spectrum runs at it.
FIT_THREADS = 1


def _normal(t: torch.Tensor) -> torch.Tensor:
    """``t`` as a normal tensor (a copy only of an inference tensor; the large index usually is one already)."""
    return t.clone() if t.is_inference() else t


def _fit_edge_plan(image: torch.Tensor, oversampling: int, fit_order: int, window: str) -> EdgeFit:
    """:func:`fit_edge_plan`'s work (called in inference mode)."""
    x = _scratch("image", tuple(image.shape), _F64, image.device).copy_(image.detach())  # (dies with the fit)
    bsz, h, w = x.shape
    dev = x.device
    # orientation: the gradient energies along the columns and the rows (forward differences)
    # (one buffer for both: the norm of dx is taken before dy overwrites it)
    diffs = _scratch("diffs", (bsz * max(h * (w - 1), (h - 1) * w),), _F64, dev)
    dx = torch.sub(x[:, :, 1:], x[:, :, :-1], out=diffs[: bsz * h * (w - 1)].view(bsz, h, w - 1))
    energy_x = torch.linalg.vector_norm(dx, dim=(1, 2))
    dy = torch.sub(x[:, 1:, :], x[:, :-1, :], out=diffs[: bsz * (h - 1) * w].view(bsz, h - 1, w))
    transposed = torch.linalg.vector_norm(dy, dim=(1, 2)) > energy_x
    n_t = int(transposed.sum())
    groups = []
    if n_t < bsz:
        sel = torch.nonzero(~transposed)[:, 0] if n_t else None
        groups.append((False, sel, x if sel is None else x[sel]))
    if n_t:
        sel = torch.nonzero(transposed)[:, 0] if n_t < bsz else None
        xt = (x if sel is None else x[sel]).transpose(1, 2).contiguous()
        groups.append((True, sel, xt))
    # the caller's float32 pixels serve the coarse smoothing as they are (one group, not transposed)
    img32 = image.detach() if image.dtype == torch.float32 and groups[0][1] is None and not groups[0][0] else None
    fits = [(tr, sel, _fit_group(xi, oversampling, fit_order, window, img32 if i == 0 else None))
            for i, (tr, sel, xi) in enumerate(groups)]
    nn = max(f["nn"] for _, _, f in fits)

    def merge(key, pad=None, fill=0.0):
        out = None
        for _, sel, f in fits:
            v = f[key]
            if pad is not None:
                v = _pad_last(v, pad, fill)
            if sel is None:
                return v
            if out is None:
                out = v.new_zeros((bsz,) + tuple(v.shape[1:]))
            out[sel] = v
        return out

    # Plan pieces in the image's own layout, padded to the common length nn.
    for tr, _, f in fits:
        if tr or len(fits) > 1:  # (one group of near-vertical edges: the flat bins are the plan's index)
            idx = f["flat"].view(-1, h * w) - (torch.arange(f["flat"].numel() // (h * w), device=dev)
                                               * f["nn"])[:, None]
            if tr:  # analysed (W, H) row-major -> the image's (H, W) layout
                idx = idx.view(-1, w, h).transpose(1, 2).reshape(idx.shape[0], -1)
            f["idx_img"] = idx
        k = torch.arange(nn, device=dev).expand(f["left"].shape[0], -1)
        f["left_p"] = torch.where(k < f["nn"], _pad_last(f["left"], nn, 0), k)
        f["right_p"] = torch.where(k < f["nn"], _pad_last(f["right"], nn, 0), k)
    off = (torch.arange(bsz, device=dev) * nn)[:, None]
    plan = SpectralPlan(
        n_bins=nn,
        bin_px=1.0 / oversampling,
        index=(fits[0][2]["flat"] if "idx_img" not in fits[0][2]
               else (merge("idx_img") + off).reshape(-1).to(torch.int32)),
        counts=torch.clamp(merge("counts", nn, 1.0), min=1.0),
        left=(merge("left_p") + off).reshape(-1),
        right=(merge("right_p") + off).reshape(-1),
        weight_left=merge("weight_left", nn, 1.0).reshape(-1),
        shift=merge("shift", nn - 2, 0.0),
        window=merge("window", nn - 2, 0.0),
        box_px=merge("box_px"),
        item_bins=merge("n_b"),
    )
    return EdgeFit(
        shape=(h, w), oversampling=oversampling, transposed=transposed, polarity=merge("polarity"),
        coefficients=merge("coefficients"), row_center=merge("row_center"), row_scale=merge("row_scale"),
        bin_origin_px=merge("bin_origin_px"), window_center_px=merge("window_center_px"),
        window_flat_px=merge("window_flat_px"), window_taper_px=merge("window_taper_px"),
        noise_std=merge("noise_std"), plan=plan,
    )
