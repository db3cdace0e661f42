"""Edge geometry of a slanted-edge ROI: orientation, fitted edge, projection bins and window.

Everything the e-SFR does that does not depend differentiably on the pixel values lives here,
so that the exact estimator (:mod:`airr.mtf.slanted_edge`) and the torch surrogate
(:mod:`airr.mtf.surrogate`) share one geometry and agree to rounding.

Frame ("analysed frame"): a near-horizontal edge is analysed on the transposed ROI, so in the
analysed frame the edge always crosses every row. Row ``r`` and column ``j`` have pixel
centres at ``(x, y) = (j, r)``. The edge is the curve ``x = x_e(r)``, a polynomial of
``t = (r - row_center) / row_scale``; a pixel's normal distance to it is
``d = (j - x_e(r)) * cos(atan(dx_e/dr))`` in pixels, positive on the bright side after the
polarity flip.
"""
from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import cv2
import numpy as np

from airr._cache import LRUCache

__all__ = ["EdgeGeometry", "fit_edge_geometry", "BinPlan", "bin_plan", "esf_from_plan", "lsf_window", "window_weights"]


@dataclass(frozen=True)
class EdgeGeometry:
    """Fitted edge and sampling plan of one ROI (all lengths in pixels of the ROI).

    Attributes:
        shape: ``(H, W)`` of the ROI as given (not transposed).
        transposed: True for a near-horizontal edge (the analysed frame is the transpose).
        polarity: +1 when the analysed frame goes dark to bright along +x, else -1.
        coefficients: polynomial coefficients ``c_k`` of ``x_e(t) = sum_k c_k t^k`` (px).
        row_center, row_scale: ``t = (r - row_center) / row_scale``.
        oversampling: bins per pixel along the normal (bin width ``1 / oversampling`` px).
        bin_origin_px: normal distance of the lower boundary of bin 0.
        n_bins: number of ESF bins.
        window_center_px: normal distance of the LSF window centre.
        window_flat_px: ``(left, right)`` half-widths where the window is 1.
        window_taper_px: ``(left, right)`` lengths of the raised-cosine tapers beyond them.
        noise_std: estimated pixel noise (image units) used to size the window.
    """

    shape: tuple[int, int]
    transposed: bool
    polarity: float
    coefficients: tuple[float, ...]
    row_center: float
    row_scale: float
    oversampling: int
    bin_origin_px: float
    n_bins: int
    window_center_px: float
    window_flat_px: tuple[float, float]
    window_taper_px: tuple[float, float]
    noise_std: float = 0.0

    @property
    def bin_px(self) -> float:
        return 1.0 / self.oversampling

    @property
    def slope(self) -> float:
        """``dx_e/dr`` at the ROI centre (pixels per row)."""
        return self.coefficients[1] / self.row_scale if len(self.coefficients) > 1 else 0.0

    @property
    def edge_angle_deg(self) -> float:
        """Angle of the edge from the nearer image axis at the ROI centre, degrees."""
        return math.degrees(math.atan(self.slope))

    @property
    def orientation(self) -> str:
        return "horizontal" if self.transposed else "vertical"

    def analysed_shape(self) -> tuple[int, int]:
        h, w = self.shape
        return (w, h) if self.transposed else (h, w)

    def edge_columns(self, rows: np.ndarray) -> np.ndarray:
        """Edge column ``x_e`` at ``rows`` (analysed frame, px)."""
        t = (np.asarray(rows, dtype=float) - self.row_center) / self.row_scale
        out = np.full_like(t, self.coefficients[-1])
        for c in self.coefficients[-2::-1]:  # Horner
            out = out * t + c
        return out

    def edge_slopes(self, rows: np.ndarray) -> np.ndarray:
        """``dx_e/dr`` at ``rows`` (px per row)."""
        t = (np.asarray(rows, dtype=float) - self.row_center) / self.row_scale
        cf = self.coefficients
        out = np.zeros_like(t)
        for k in range(len(cf) - 1, 0, -1):
            out = out * t + k * cf[k]
        return out / self.row_scale

    def normal_distances(self) -> np.ndarray:
        """``(H', W')`` signed normal distance of every pixel centre, analysed frame (px)."""
        h, w = self.analysed_shape()
        rows = np.arange(h, dtype=float)
        cos_r = 1.0 / np.sqrt(1.0 + self.edge_slopes(rows) ** 2)
        d = (np.arange(w, dtype=float)[None, :] - self.edge_columns(rows)[:, None]) * cos_r[:, None]
        return self.polarity * d


# ---------------------------------------------------------------------------------------------
# Binning plan (cached: the surrogate reuses it every iteration)
# ---------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class BinPlan:
    """Where each pixel goes and how empty bins are filled.

    Attributes:
        index: ``(H'*W',)`` bin of each pixel of the analysed frame, row-major.
        counts: ``(n_bins,)`` pixels per bin.
        fill_left, fill_right: ``(n_bins,)`` non-empty bins that an empty bin interpolates
            between (a non-empty bin names itself twice).
        fill_weight: ``(n_bins,)`` weight of ``fill_left`` (linear interpolation).
        slope_shift: ``(n_bins,)`` ``(centre - mean position) / (mean position span of the
            two neighbours)``: the ESF at a bin centre is the bin mean plus this times the
            neighbours' difference (first-order correction of uneven phases in a bin).
        box_px: width of the box with the same second moment as the samples' offsets from
            their bin means (``bin_px`` for evenly spread phases); its sinc is divided out.
        empty_fraction: fraction of empty bins in the well-covered central part.
    """

    index: np.ndarray
    counts: np.ndarray
    fill_left: np.ndarray
    fill_right: np.ndarray
    fill_weight: np.ndarray
    slope_shift: np.ndarray
    box_px: float
    empty_fraction: float


def _bin_index(d: np.ndarray, origin: float, bin_px: float, n_bins: int) -> np.ndarray:
    idx = np.floor((d - origin) / bin_px).astype(np.int64)
    return np.clip(idx, 0, n_bins - 1)


def _fill_plan(counts: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    n = counts.size
    full = np.flatnonzero(counts > 0)
    k = np.arange(n)
    pos = np.searchsorted(full, k)  # first non-empty bin >= k
    right = full[np.clip(pos, 0, full.size - 1)]
    left = full[np.clip(pos - 1, 0, full.size - 1)]
    is_full = counts > 0
    left = np.where(is_full, k, np.where(pos == 0, right, left))
    right = np.where(is_full, k, np.where(pos >= full.size, left, right))
    span = (right - left).astype(float)
    wl = np.where(span > 0, (right - k) / np.where(span > 0, span, 1.0), 1.0)
    return left, right, wl


def esf_from_plan(values: np.ndarray, plan: BinPlan) -> np.ndarray:
    """``(n_bins,)`` binned ESF of the analysed-frame ``values`` (empty bins interpolated)."""
    sums = np.bincount(plan.index, weights=values.ravel(), minlength=plan.counts.size)
    raw = sums / np.maximum(plan.counts, 1)
    e = plan.fill_weight * raw[plan.fill_left] + (1.0 - plan.fill_weight) * raw[plan.fill_right]
    out = e.copy()
    out[1:-1] += plan.slope_shift[1:-1] * (e[2:] - e[:-2])
    return out


def window_weights(geom: EdgeGeometry, positions_px: np.ndarray) -> np.ndarray:
    """Flat-top raised-cosine LSF window of ``geom`` at normal distances ``positions_px``."""
    u = positions_px - geom.window_center_px
    out = np.ones_like(u)
    for side, sign in ((0, -1.0), (1, 1.0)):
        flat, taper = geom.window_flat_px[side], geom.window_taper_px[side]
        beyond = sign * u - flat
        sel = (sign * u > 0) & (beyond > 0)
        if taper > 0:
            val = np.where(beyond < taper, 0.5 * (1.0 + np.cos(np.pi * beyond / max(taper, 1e-12))), 0.0)
        else:
            val = np.zeros_like(u)
        out = np.where(sel, val, out)
    return out


_PLANS: LRUCache[BinPlan] = LRUCache(64)


def _sampling_key(geom: EdgeGeometry) -> tuple:
    return (geom.shape, geom.transposed, geom.polarity, geom.coefficients, geom.row_center,
            geom.row_scale, geom.oversampling, geom.bin_origin_px, geom.n_bins)


def _build_plan(geom: EdgeGeometry, d: np.ndarray) -> BinPlan:
    idx = _bin_index(d, geom.bin_origin_px, geom.bin_px, geom.n_bins)
    counts = np.bincount(idx, minlength=geom.n_bins)
    left, right, wl = _fill_plan(counts)
    centres = geom.bin_origin_px + (np.arange(geom.n_bins) + 0.5) * geom.bin_px
    # The core: distances that every row covers (both ROI sides are in every row).
    h, w = geom.analysed_shape()
    dd = d.reshape(h, w)
    ends = np.sort(np.stack([dd[:, 0], dd[:, -1]]), axis=0)
    core = (centres >= ends[0].max()) & (centres <= ends[1].min())
    empty = float(np.mean(counts[core] == 0)) if core.any() else 0.0
    # Mean sample position of each bin (empty bins: their centre). The binned value belongs
    # there, not at the centre; a first-order step along the local ESF slope moves it back.
    sums = np.bincount(idx, weights=d, minlength=geom.n_bins)
    mean_pos = np.where(counts > 0, sums / np.maximum(counts, 1), centres)
    shift = np.zeros(geom.n_bins)
    span = mean_pos[2:] - mean_pos[:-2]
    shift[1:-1] = (centres[1:-1] - mean_pos[1:-1]) / span
    # Averaging in a bin is a box of width bin_px only for evenly spread phases; near a
    # tangent of 1/oversampling the samples cluster. The equivalent box has the same second
    # moment about the bin mean positions: width sqrt(12 var).
    delta = d - mean_pos[idx]
    box = float(np.sqrt(12.0 * np.mean(delta * delta)))
    for a in (idx, counts, left, right, wl, shift):
        a.setflags(write=False)
    plan = BinPlan(idx, counts, left, right, wl, shift, box, empty)
    _PLANS.put(_sampling_key(geom), plan)
    return plan


def bin_plan(geom: EdgeGeometry) -> BinPlan:
    """The (cached) binning plan of ``geom``; see :class:`BinPlan`."""
    plan = _PLANS.get(_sampling_key(geom))
    if plan is None:
        plan = _build_plan(geom, geom.normal_distances().ravel())
    return plan


def lsf_window(geom: EdgeGeometry) -> np.ndarray:
    """``(n_bins - 2,)`` window of ``geom`` at the LSF samples (bin centres 1..n-2)."""
    centres = geom.bin_origin_px + (np.arange(1, geom.n_bins - 1) + 0.5) * geom.bin_px
    return window_weights(geom, centres)


# ---------------------------------------------------------------------------------------------
# Edge finding and fitting
# ---------------------------------------------------------------------------------------------


def _orientation(img: np.ndarray) -> bool:
    """True when the edge is near-horizontal (gradient energy mostly along the rows)."""
    gx = np.diff(img, axis=1)
    gy = np.diff(img, axis=0)
    return float(np.sum(gy * gy)) > float(np.sum(gx * gx))


def _vander(t: np.ndarray, order: int) -> np.ndarray:
    return t[:, None] ** np.arange(order + 1)[None, :]


def _robust_polyfit(v: np.ndarray, x: np.ndarray, w: np.ndarray,
                    floor_px: float = 0.25, passes: int = 2) -> np.ndarray:
    """Weighted least squares on the Vandermonde ``v`` with MAD rejection of outlying rows."""
    pos = w > 0
    keep = pos
    coef = np.zeros(v.shape[1])
    for _ in range(passes + 1):
        if np.count_nonzero(keep) < v.shape[1] + 1:
            keep = pos
        vw = v * (w * keep)[:, None]
        coef = np.linalg.solve(vw.T @ v, vw.T @ x)
        res = np.abs(x - v @ coef)
        r = res[keep]
        mad = 1.4826 * float(np.partition(r, r.size // 2)[r.size // 2])  # (upper) median
        keep = pos & (res <= max(4.0 * mad, floor_px))
    return coef


def _row_centroids(deriv: np.ndarray, centre: np.ndarray, half: float):
    """Hann-weighted centroid of each row of ``deriv`` around ``centre`` (half-width ``half``).

    ``deriv[:, k]`` is the derivative at column ``k + 1``. Only the band of ``2 * half + 1``
    columns around each row's centre is read (vectorised gather, no loop over rows).
    """
    h, n = deriv.shape
    m = int(math.ceil(half))
    start = np.clip(np.rint(centre).astype(np.int64) - 1 - m, 0, max(n - 2 * m - 1, 0))
    cols = start[:, None] + np.arange(min(2 * m + 1, n))[None, :]
    xs = cols + 1.0
    band = np.take_along_axis(deriv, cols, axis=1)
    u = (xs - centre[:, None]) * (1.0 / half)
    wgt = np.cos(0.5 * np.pi * np.clip(u, -1.0, 1.0)) ** 2 * band
    m0 = wgt.sum(axis=1)
    m1 = (wgt * xs).sum(axis=1)
    c = np.where(m0 > 0, m1 / np.where(m0 > 0, m0, 1.0), centre)
    return c, np.clip(m0, 0.0, None)


def _coarse_esf(d: np.ndarray, values: np.ndarray, bin_px: float) -> tuple[np.ndarray, np.ndarray]:
    """Bin centres and binned ESF (empty bins interpolated) for sizing the centroid window."""
    origin = math.floor(d.min() / bin_px) * bin_px
    n = int(math.floor((d.max() - origin) / bin_px)) + 1
    idx = np.clip(np.floor((d - origin) / bin_px).astype(np.int64), 0, n - 1)
    cnt = np.bincount(idx, minlength=n)
    s = np.bincount(idx, weights=values, minlength=n)
    ok = cnt > 0
    centres = origin + (np.arange(n) + 0.5) * bin_px
    return centres, np.interp(centres, centres[ok], s[ok] / cnt[ok])


def _rise_width(centres: np.ndarray, esf: np.ndarray) -> tuple[float, float, float]:
    """10-90 % rise distance of an increasing ESF and its two plateau levels."""
    n = esf.size
    k = max(2, n // 8)
    lo, hi = float(np.mean(esf[:k])), float(np.mean(esf[-k:]))
    if hi <= lo:
        return float("nan"), lo, hi
    z = (esf - lo) / (hi - lo)
    i10 = int(np.argmax(z >= 0.1))
    i90 = n - 1 - int(np.argmax(z[::-1] <= 0.9))
    return float(max(centres[i90] - centres[i10], 0.0)), lo, hi


def fit_edge_geometry(
    image: np.ndarray,
    *,
    oversampling: int = 4,
    fit_order: int = 1,
    window: str = "auto",
) -> tuple[EdgeGeometry, dict]:
    """Find, fit and sample the edge of a checked ``(H, W)`` float64 ROI.

    Two-pass fit: a coarse per-row edge from the smoothed derivative (robust line), then twice
    a Hann-weighted centroid of the row derivative around the fitted edge, refitted with a
    weighted, outlier-rejecting polynomial. The window is sized to the LSF's extent above the
    noise (noise-free: no truncation at all; see :func:`_window_extent`).

    Args:
        image: ``(H, W)`` float64 ROI (already checked).
        oversampling: bins per pixel along the normal.
        fit_order: polynomial order of the edge (1 = straight).
        window: ``"auto"`` (noise-adaptive flat-top), ``"none"`` (no window) or ``"hann"``
            (edge-centred Hann over the shorter side's full extent).

    Returns:
        The geometry and a dict of diagnostics (``rows_used``, ``levels``, ``rise_px``).
    """
    transposed = _orientation(image)
    img = image.T if transposed else image
    h, w = img.shape
    rows = np.arange(h, dtype=float)
    xs = np.arange(1, w - 1, dtype=float)
    deriv = 0.5 * (img[:, 2:] - img[:, :-2])
    polarity = 1.0 if deriv.sum() >= 0 else -1.0
    deriv = polarity * deriv

    # Pass 0: coarse per-row edge at the peak of the smoothed derivative.
    sm = cv2.GaussianBlur(img, (0, 0), sigmaX=1.5, sigmaY=1.5, borderType=cv2.BORDER_REPLICATE)
    sd = polarity * 0.5 * (sm[:, 2:] - sm[:, :-2])
    sd[:, :2] = -np.inf
    sd[:, -2:] = -np.inf
    k = np.argmax(sd, axis=1)
    kk = np.clip(k, 1, sd.shape[1] - 2)
    ridx = np.arange(h)
    a, b, c = sd[ridx, kk - 1], sd[ridx, kk], sd[ridx, kk + 1]
    den = a - 2 * b + c
    ok = np.isfinite(den) & (den < 0)
    sub = np.zeros(h)
    sub[ok] = 0.5 * (a[ok] - c[ok]) / den[ok]
    peak = xs[kk] + np.clip(sub, -1, 1)
    row_center = (h - 1) / 2.0
    row_scale = max((h - 1) / 2.0, 1.0)
    t = (rows - row_center) / row_scale
    v1 = _vander(t, 1)
    vn = _vander(t, fit_order)
    coef = _robust_polyfit(v1, peak, np.ones(h), floor_px=1.0)
    if fit_order > 1:
        coef = np.concatenate([coef, np.zeros(fit_order - 1)])

    def geom_for(cf: np.ndarray) -> EdgeGeometry:  # the edge only; bins and window come last
        return EdgeGeometry((image.shape[0], image.shape[1]), transposed, polarity, tuple(float(v) for v in cf),
                            row_center, row_scale, oversampling, 0.0, 1, 0.0, (0.0, 0.0), (0.0, 0.0))

    # Width of the edge from a coarse ESF, to size the centroid window.
    d0 = geom_for(coef).normal_distances()
    cen0, esf0 = _coarse_esf(d0.ravel(), img.ravel(), 0.5)
    rise, _, _ = _rise_width(cen0, esf0)
    if not math.isfinite(rise):
        rise = 4.0
    half = float(np.clip(2.5 * rise + 3.0, 4.0, 0.45 * w))

    weights = np.ones(h)
    for _ in range(2):
        centre = np.polynomial.polynomial.polyval(t, coef)
        cents, m0 = _row_centroids(deriv, centre, half)
        weights = m0
        coef = _robust_polyfit(vn, cents, weights, floor_px=0.1, passes=1)
    rows_used = int(np.sum(weights > 0))

    # Final bins (the plan is cached for the spectrum and the surrogate) and window.
    base = geom_for(coef)
    d = base.normal_distances().ravel()
    bin_px = 1.0 / oversampling
    values = img.ravel()
    origin = math.floor(d.min() / bin_px) * bin_px
    n_bins = int(math.floor((d.max() - origin) / bin_px)) + 1
    sampled = dataclasses.replace(base, bin_origin_px=float(origin), n_bins=n_bins)
    plan = _build_plan(sampled, d)
    cnt = plan.counts
    esf = esf_from_plan(values, plan)
    centres = origin + (np.arange(n_bins) + 0.5) * bin_px
    # Noise: robust spread of the pixels about the (interpolated) ESF.
    # (the residuals have zero median by construction; every fourth pixel is plenty for a
    # robust scale: 1.4826 x the median absolute residual)
    pos = (d[::4] - origin) / bin_px - 0.5
    i0 = np.clip(np.floor(pos).astype(np.int64), 0, n_bins - 2)
    resid = np.abs(values[::4] - (esf[i0] + (pos - i0) * (esf[i0 + 1] - esf[i0])))
    noise = float(1.4826 * np.partition(resid, resid.size // 2)[resid.size // 2])
    rise, lo, hi = _rise_width(centres, esf)
    lsf = 0.5 * (esf[2:] - esf[:-2])
    lcent = centres[1:-1]
    pk = int(np.argmax(lsf))
    # Window centre: LSF centroid within the edge region.
    sel = np.abs(lcent - lcent[pk]) <= half
    wl = np.clip(lsf[sel], 0, None)
    wc = float(np.sum(wl * lcent[sel]) / np.sum(wl)) if wl.sum() > 0 else float(lcent[pk])
    span_l, span_r = wc - lcent[0], lcent[-1] - wc
    if window == "none":
        flat, taper = (span_l + 1.0, span_r + 1.0), (0.0, 0.0)
    elif window == "hann":
        hw = min(span_l, span_r)
        flat, taper = (0.0, 0.0), (hw, hw)
    else:
        ext_l, ext_r = _window_extent(lsf, lcent, pk, cnt, noise, bin_px)
        fl = min(1.5 * (wc - ext_l) + 2.0, span_l)
        fr = min(1.5 * (ext_r - wc) + 2.0, span_r)
        flat = (fl, fr)
        taper = (max(0.5 * fl, 1.0), max(0.5 * fr, 1.0))
    geom = dataclasses.replace(sampled, window_center_px=wc, window_flat_px=(float(flat[0]), float(flat[1])),
                               window_taper_px=(float(taper[0]), float(taper[1])), noise_std=noise)
    info = {"rows_used": rows_used, "levels": (lo, hi), "rise_px": rise, "centroid_half_px": half}
    return geom, info


def _window_extent(lsf: np.ndarray, pos: np.ndarray, pk: int, counts: np.ndarray,
                   noise: float, bin_px: float) -> tuple[float, float]:
    """Normal distances (left, right) where the smoothed LSF sinks into the noise.

    The LSF is smoothed by a Gaussian of 1 px; its noise is ``||k|| * noise / sqrt(n)`` with
    ``k`` the smoothing-plus-difference kernel and ``n`` the median pixels per bin. Walking out
    from the peak, the extent ends at the first sample below three times that (or below
    1e-9 of the peak on noise-free data, which then keeps the whole LSF).
    """
    s = 1.0 / bin_px
    r = int(math.ceil(4 * s))
    g = np.exp(-0.5 * (np.arange(-r, r + 1) / s) ** 2)
    g /= g.sum()
    ls = np.convolve(lsf, g, mode="same")
    kern = np.convolve(g, np.array([0.5, 0.0, -0.5]))
    n_med = max(float(np.median(counts[counts > 0])), 1.0)
    thr = max(3.0 * float(np.linalg.norm(kern)) * noise / math.sqrt(n_med), 1e-9 * float(ls.max()))
    pk = int(np.argmax(ls))
    below = ls < thr
    right = np.flatnonzero(below[pk:])
    left = np.flatnonzero(below[: pk + 1][::-1])
    ir = pk + int(right[0]) if right.size else ls.size - 1
    il = pk - int(left[0]) if left.size else 0
    return float(pos[il]), float(pos[ir])
