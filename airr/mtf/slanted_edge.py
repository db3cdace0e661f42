"""Exact slanted-edge MTF (ISO 12233 e-SFR), in NumPy.

Steps (docs/design-notes.md, section 5): orientation and polarity; per-row edge location (Hann-weighted
centroid of the row derivative, two passes around a robust fit); a straight (or polynomial)
edge fit; projection of every pixel onto the edge normal into ``oversampling`` bins per pixel
with empty bins interpolated; LSF by central difference; a flat-top window sized to the LSF's
extent above the noise (no truncation on noise-free data); DFT; division by the exact
transfer of the central difference, ``sinc(2 f dx)``, and of the bin averaging,
``sinc(f dx)`` (``dx`` the bin width; the box of equal second moment when the pixel phases
cluster in the bins). Each bin mean is moved to its bin centre along the local ESF slope
(uneven pixel phases in a bin otherwise mix MTF(1 - f) into MTF(f)). Projection onto the
normal makes the frequencies those along the normal, so no separate slope correction of the
frequency axis is needed.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from airr.mtf.band import mean_mtf
from airr.mtf._common import check_oversampling, check_pixel_pitch, check_roi_array, spectral_correction
from airr.mtf.geometry import EdgeGeometry, bin_plan, esf_from_plan, fit_edge_geometry, lsf_window

__all__ = ["MTFResult", "slanted_edge_mtf"]

_API = "airr.slanted_edge_mtf()"
_WINDOWS = ("auto", "none", "hann")


@dataclass
class MTFResult:
    """Result of :func:`slanted_edge_mtf`.

    Attributes:
        frequencies: ``(K,)`` frequencies along the edge normal, cycles per unit of
            ``pixel_pitch`` (lp/mm for a pitch in mm), from 0 to ``f_max_cy_px`` (default
            1 cycle/pixel, twice Nyquist), step 1/256 cycle/pixel for ROIs up to 256 px.
        mtf: ``(K,)`` MTF (1 at f = 0).
        esf: ``(N,)`` oversampled edge spread function, image units, dark to bright.
        lsf: ``(N - 2,)`` line spread function (central difference of ``esf``, unwindowed).
        esf_distance_px: ``(N,)`` normal distance of each ESF sample from the edge, pixels.
        edge_angle_deg: angle of the edge from the nearer image axis, degrees.
        mtf50, mtf10: frequencies (same unit as ``frequencies``) where the MTF first falls
            to 0.5 and 0.1; NaN if it does not within the returned range.
        warnings: plain sentences on anything that makes the result doubtful.
        geometry: the fitted edge and sampling plan; pass it to
            :func:`airr.mtf.surrogate_mtf` to reuse the fit.
        pixel_pitch: the pitch the frequencies are scaled with.
        noise_std: estimated pixel noise, image units.
        levels: ``(dark, bright)`` plateau levels of the ESF, image units.
    """

    frequencies: np.ndarray
    mtf: np.ndarray
    esf: np.ndarray
    lsf: np.ndarray
    esf_distance_px: np.ndarray
    edge_angle_deg: float
    mtf50: float
    mtf10: float
    warnings: list[str] = field(default_factory=list)
    geometry: EdgeGeometry | None = None
    pixel_pitch: float = 1.0
    noise_std: float = 0.0
    levels: tuple[float, float] = (0.0, 0.0)

    @property
    def orientation(self) -> str:
        return self.geometry.orientation if self.geometry is not None else "vertical"

    def mean_mtf(self, f_max: float) -> float:
        """Mean MTF over ``0 < f <= f_max`` (``f_max`` in cycles per unit of the pitch).

        See :func:`airr.mtf.mean_mtf`; ``f_max=1.0`` with a pitch in mm is the
        paper's mean below 1 lp/mm.
        """
        return mean_mtf(self.frequencies, self.mtf, f_max, api="MTFResult.mean_mtf()")


def n_fft_for(geom: EdgeGeometry) -> int:
    """FFT length: at least 256 px of normal distance (1/256 cycle/px spacing), a power of 2."""
    need = max(geom.n_bins - 2, 256 * geom.oversampling)
    return 1 << int(math.ceil(math.log2(need)))


def default_frequencies_px(geom: EdgeGeometry, f_max_cy_px: float = 1.0) -> np.ndarray:
    """The frequency grid (cycles/px, 0 to ``f_max_cy_px``) of the exact estimator for ``geom``."""
    n_fft = n_fft_for(geom)
    df = 1.0 / (n_fft * geom.bin_px)
    return np.arange(int(math.floor(f_max_cy_px / df + 1e-9)) + 1) * df


def _crossing(f: np.ndarray, m: np.ndarray, level: float, exact) -> float:
    """First frequency where the MTF falls to ``level``: grid bracket, then Illinois steps on
    the exact (continuous) DFT magnitude."""
    below = np.flatnonzero(m < level)
    if below.size == 0 or below[0] == 0:
        return float("nan")
    k = int(below[0])
    a, b = float(f[k - 1]), float(f[k])
    fa, fb = float(m[k - 1]) - level, float(m[k]) - level
    side = 0
    for _ in range(8):
        c = b - fb * (b - a) / (fb - fa)
        fc = exact(c) - level
        if abs(fc) < 1e-9:
            return c
        if (fc > 0) == (fa > 0):
            a, fa = c, fc
            if side == -1:
                fb *= 0.5
            side = -1
        else:
            b, fb = c, fc
            if side == 1:
                fa *= 0.5
            side = 1
    return float(b - fb * (b - a) / (fb - fa))


def _warnings(img: np.ndarray, geom: EdgeGeometry, info: dict, int_max: float | None,
              empty_fraction: float) -> list[str]:
    """Plain sentences on every condition that makes the result doubtful (see MTFResult)."""
    out: list[str] = []
    lo, hi = info["levels"]
    step = hi - lo
    angle = abs(geom.edge_angle_deg)
    if angle < 1.5:
        out.append(f"The edge angle is {angle:.2f} deg, near 0: few pixel phases per row; use 2 to 40 deg.")
    if angle > 40.0:
        out.append(f"The edge angle is {angle:.2f} deg, near 45: pixel phases repeat and the orientation is "
                   "ambiguous; use 2 to 40 deg.")
    if empty_fraction > 0.1:
        out.append(f"{100 * empty_fraction:.0f} % of the oversampled bins near the edge are empty (the angle's "
                   "tangent is close to a simple fraction such as 1/2); empty bins were interpolated.")
    if lo > 0 and hi / lo < 1.5:  # a ratio needs linear data with a positive dark level
        out.append(f"Low contrast: bright/dark = {hi / lo:.2f}:1 (below 1.5:1); the edge fit and the MTF "
                   "are sensitive to noise and non-uniformity.")
    noise = geom.noise_std
    if step > 0 and noise / step > 0.02:
        out.append(f"Heavy noise: the pixel noise is {100 * noise / step:.1f} % of the edge step (above 2 %); "
                   "the MTF is biased high at high frequencies and MTF50 is uncertain.")
    vmax, vmin = float(img.max()), float(img.min())
    at_max = float(np.mean(img == vmax))
    at_min = float(np.mean(img == vmin))
    clipped = []
    if int_max is not None:
        if vmax >= int_max and at_max > 0.001:
            clipped.append(f"{100 * at_max:.1f} % of pixels at the maximum code {vmax:g}")
        if vmin <= 0 and at_min > 0.001:
            clipped.append(f"{100 * at_min:.1f} % at 0")
    elif noise > 1e-4 * max(step, 1e-300):
        if at_max > 0.01:
            clipped.append(f"{100 * at_max:.1f} % of pixels exactly at the maximum {vmax:g}")
        if at_min > 0.01:
            clipped.append(f"{100 * at_min:.1f} % exactly at the minimum {vmin:g}")
    if clipped:
        out.append("Clipping: " + ", ".join(clipped) + "; clipped plateaus bias the ESF and the MTF.")
    h = geom.analysed_shape()[0]
    rows_used = info["rows_used"]
    if rows_used < 0.75 * h:
        out.append(f"Only {rows_used} of {h} rows gave an edge location; the ROI may hold no single straight edge.")
    w = geom.analysed_shape()[1]
    edge_x = geom.edge_columns(np.array([0.0, h - 1.0]))
    margin = float(min(edge_x.min(), (w - 1) - edge_x.max()))
    if margin < 2.0 * info["rise_px"] + 2.0:
        out.append(f"The edge comes within {margin:.1f} px of the ROI border; the LSF is truncated.")
    return out


def slanted_edge_mtf(
    image: np.ndarray,
    pixel_pitch: float = 1.0,
    *,
    oversampling: int = 4,
    fit_order: int = 1,
    window: str = "auto",
    f_max_cy_px: float = 1.0,
) -> MTFResult:
    """MTF of a slanted-edge ROI along the edge normal (ISO 12233 e-SFR, done carefully).

    Args:
        image: ``(H, W)`` ROI with one straight edge at 2 to 40 degrees from the column axis
            (near-vertical) or the row axis (near-horizontal), either polarity; linear
            intensities (see :func:`airr.mtf.read_image` for gamma-encoded files). Integer
            arrays are taken as codes (0..dtype max) for the clipping check.
        pixel_pitch: pixel pitch in any length unit; frequencies come out in cycles per that
            unit (lp/mm for mm). Must be positive.
        oversampling: ESF bins per pixel along the normal (ISO: 4).
        fit_order: polynomial order of the edge fit (1 = straight; 2..5 for lens distortion).
        window: LSF window. ``"auto"`` (default): flat over the LSF's extent above the noise
            with raised-cosine tapers beyond, centred on the edge; on noise-free data it
            covers the whole LSF (no truncation). ``"none"``: no window. ``"hann"``: an
            edge-centred Hann window (the classic choice; biased for wide LSFs).
        f_max_cy_px: highest returned frequency, cycles/pixel (at most ``oversampling / 4``).

    Returns:
        :class:`MTFResult`; its ``warnings`` list every condition that makes it doubtful.

    Raises:
        ValueError: for an array that is not 2-D, NaN or Inf values, a constant image, a side
            under 16 px, a non-positive pitch, an unknown window, no detectable edge, or an
            edge too close to 0 degrees to cover a full phase cycle over the ROI's rows.
    """
    pitch = check_pixel_pitch(_API, pixel_pitch)
    oversampling = check_oversampling(_API, oversampling)
    if window not in _WINDOWS:
        raise ValueError(f"{_API}: unknown window {window!r}; allowed: {', '.join(_WINDOWS)}.")
    if isinstance(fit_order, bool) or int(fit_order) != fit_order or not 1 <= fit_order <= 5:
        raise ValueError(f"{_API}: fit_order must be an integer from 1 to 5; got {fit_order!r}.")
    if not (0 < f_max_cy_px <= oversampling / 4.0 + 1e-12):
        raise ValueError(f"{_API}: f_max_cy_px must be in (0, {oversampling / 4.0:g}]; got {f_max_cy_px!r}.")
    raw = np.asarray(image)
    int_max = float(np.iinfo(raw.dtype).max) if np.issubdtype(raw.dtype, np.integer) else None
    img = check_roi_array(_API, raw)

    geom, info = fit_edge_geometry(img, oversampling=oversampling, fit_order=int(fit_order), window=window)
    return _spectrum(img, geom, info, pitch, f_max_cy_px, int_max)


def _spectrum(img: np.ndarray, geom: EdgeGeometry, info: dict, pitch: float, f_max_cy_px: float,
              int_max: float | None) -> MTFResult:
    lo, hi = info["levels"]
    noise = geom.noise_std
    if not hi - lo > 3.0 * noise or not hi > lo:
        raise ValueError(
            f"{_API}: no edge found: the ESF step {hi - lo:.3g} is not above 3x the pixel noise {noise:.3g}; "
            "the ROI needs one straight edge between two uniform regions."
        )
    h = geom.analysed_shape()[0]
    cycles = (h - 1) * abs(geom.slope)
    if cycles < 1.0:
        min_deg = math.degrees(math.atan(1.0 / max(h - 1, 1)))
        raise ValueError(
            f"{_API}: the edge at {geom.edge_angle_deg:.2f} deg covers {cycles:.2f} pixel phase cycles over "
            f"{h} rows; at least one full cycle is needed ((rows - 1) * tan(angle) >= 1, i.e. an angle of at "
            f"least {min_deg:.2f} deg for this ROI, 2 to 40 deg recommended)."
        )
    plan = bin_plan(geom)
    a_img = img.T if geom.transposed else img
    esf = esf_from_plan(a_img, plan)
    bin_px = geom.bin_px
    lsf = 0.5 * (esf[2:] - esf[:-2])
    lw = lsf * lsf_window(geom)
    n_fft = n_fft_for(geom)
    f_px = default_frequencies_px(geom, f_max_cy_px)
    spec = np.abs(np.fft.rfft(lw, n_fft))[: f_px.size]
    dc = abs(lw.sum())
    mtf = spec / dc / spectral_correction(f_px, bin_px, plan.box_px)
    pos = np.arange(lw.size) * bin_px

    def exact(fp: float) -> float:
        v = abs(np.dot(lw, np.exp((-2j * np.pi * fp) * pos)))
        a, b = 2.0 * np.pi * fp * bin_px, np.pi * fp * plan.box_px
        corr = (math.sin(a) / a if a > 0 else 1.0) * (math.sin(b) / b if b > 0 else 1.0)
        return v / dc / corr

    mtf50 = _crossing(f_px, mtf, 0.5, exact) / pitch
    mtf10 = _crossing(f_px, mtf, 0.1, exact) / pitch
    centres = geom.bin_origin_px + (np.arange(geom.n_bins) + 0.5) * bin_px
    warns = _warnings(img, geom, info, int_max, plan.empty_fraction)
    return MTFResult(
        frequencies=f_px / pitch,
        mtf=mtf,
        esf=esf,
        lsf=lsf,
        esf_distance_px=centres,
        edge_angle_deg=geom.edge_angle_deg,
        mtf50=mtf50,
        mtf10=mtf10,
        warnings=warns,
        geometry=geom,
        pixel_pitch=pitch,
        noise_std=noise,
        levels=(lo, hi),
    )
