"""Chart-aware edge finding: the slanted dark square of an ISO 12233-style chart.

A real capture of a mid-air image holds many straight edges: the display bezel, the torn
paper mask that cuts the lit area, bars and labels of the chart. Only the four sides of the
chart's slanted dark square are edges of the image itself with the chart's own contrast on
both sides. :func:`find_chart_square` finds that square and :func:`measure_chart_square`
measures all four sides with the ISO estimator (:func:`airr.mtf.slanted_edge_mtf`) and
combines them into one MTF per capture.

How the square is found (:func:`find_chart_square`, OpenCV):

1. The image is reduced to about 1500 px on its long side (area average), contrast-stretched
   and split into lit and dark by Otsu's threshold; a second split takes Otsu's threshold of
   the dark class (a dim chart beside hardware much brighter than it falls in the first
   split's dark class). In each split the largest lit component is the chart (for the cut
   square below).
2. The square is a *hole* of a lit component: a dark region enclosed by lit chart on every
   side. A bezel or the unlit area beyond the torn mask touches the outside of the chart and
   is never a hole, so neither can be taken for the square. Holes are kept if their convex
   hull simplifies to 4 vertices, their solidity (area / hull area) is at least 0.95, the
   ratio of the longest to the shortest side is at most 1.5 (oblique views up to about 45
   degrees) and every corner is 90 +- 25 degrees. The holes of every lit component are
   candidates (lit hardware beside the chart, a display's frame, may be a component of its
   own and larger than the chart).
   A square **cut by the mask** runs into the unlit surround and is no hole, but it is a bay
   of the chart (inside its convex hull, lit chart outside three of its sides). Each bay is
   opened with a disc of a fifth of its inscribed radius (removing the slivers a torn edge
   leaves along the hull), and a part that passes the same tests with lit chart outside at
   least three sides is a candidate too; its side without lit chart beyond it is marked
   ``cut``.
   The candidate with the most sides slanted by 1 to 40 degrees from the image axes wins
   (each side's angle from a line fitted to the outline; a cut side not counted): the
   chart's square is slanted on purpose, a frame's dark window is usually square to the
   camera, and an unslanted side cannot be measured. Then a hole before a cut square, the
   first split before the second, the larger before the smaller.
3. Each side is refined at full resolution: along its middle 70 %, profiles across the side
   (bilinear samples of the lightly smoothed image) give the sub-pixel position where the
   profile crosses the middle between the square's level and the lit level; a line is fitted
   to those points (total least squares) and the corners are the intersections of adjacent
   lines. The RMS distance of the points inside the ROI's span from their own line is the
   side's straightness residual. A cut side keeps the coarse outline's line (it is the
   mask's edge).
   Ghost light can make the levels vary across the square and along its sides, so that the
   one middle level crosses a side on its edge's shoulder (tens of px off on a blurred
   edge). Where that middle is far from the side's profiles' own middles (the medians of
   each profile's two ends; :data:`_OWN_LEVELS_BEYOND`), the side is located again, twice,
   with each profile cut at its own middle, the profiles centred on the line found before
   (not on a cut square: next to the cut the profiles run into the mask's blur).
   Given approximate ``corners`` (a square already found, mapped into a rectified window),
   the search of steps 1-2 is skipped and only this step runs.

Which edges are measured (:func:`measure_chart_square`): one square ROI per side, centred on
the side's midpoint, at most 60 % of the side long (so no corner enters it; next to a cut,
a quarter ROI further from the cut, where the side bends into the mask's blur);
near-horizontal sides are rotated by 90 degrees for the estimator. A side is rejected, with
the reason recorded, when

* it is cut (it borders the unlit surround: the mask's edge, not the chart's);
* its ROI is not inside the image;
* its straightness residual exceeds ``max_straightness_px`` (a torn or wavy edge);
* its edge angle is outside 1 to 40 degrees from the nearer axis (the estimator's range;
  next to a cut, the estimator's angle inside the ROI);
* the ESF's plateaus are not the square's dark level on one side and the lit chart's level on
  the other (each within ``level_tolerance`` of the lit-dark range): something else than
  the square and the lit chart is inside the ROI;
* the dark plateau is below ``min_dark_fraction`` of the square's level: the unlit surround
  beyond the torn mask or a bezel (darker than the printed black seen through the display);
* the contrast ``bright / dark`` is below ``min_contrast``.

The capture's MTF is the mean over the accepted sides; its uncertainty is their spread,
``std / sqrt(n)`` (ddof 1), which also holds any real anisotropy of the blur between the
horizontal and vertical directions.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Callable

import cv2
import numpy as np

from airr._stats import standard_error
from airr.mtf._common import MIN_ROI_PX, check_pixel_pitch, check_roi_array
from airr.mtf.slanted_edge import MTFResult, slanted_edge_mtf

__all__ = [
    "SIDE_NAMES",
    "ChartMTF",
    "ChartSquare",
    "EdgeMTF",
    "SquareEdge",
    "chart_square_at",
    "find_chart_square",
    "measure_chart_square",
    "square_levels",
]

_API = "airr.mtf.find_chart_square()"
_MEASURE_API = "airr.mtf.measure_chart_square()"
#: The sides in the order the corners run (clockwise on screen, from the top-left corner).
SIDE_NAMES = ("top", "right", "bottom", "left")
_WORK_PX = 1500  # long side of the reduced image the square is searched in
_MIN_SOLIDITY = 0.95
_MAX_SIDE_RATIO = 1.5
_MAX_CORNER_DEV_DEG = 25.0
#: a cut square's side is lit if the chart lies this far (fraction of the side) outside it
_CUT_PROBE = 0.08
#: a side is cut at each profile's own middle level where the square's and chart's middle is
#: further than this fraction of a profile's own range from it (at the 90th percentile of the
#: side's profiles): between the bundled photos without ghost light and the sides of the
#: 25-degree 2024-09-08 photo, which has it (docs/real-captures.md, step 2)
_OWN_LEVELS_BEYOND = 0.15
#: the side slants :func:`measure_chart_square` accepts by default (degrees from the nearer axis)
_MIN_SLANT_DEG, _MAX_SLANT_DEG = 1.0, 40.0


@dataclass(frozen=True)
class SquareEdge:
    """One side of the chart square and its ROI.

    Attributes:
        name: ``"top"``, ``"right"``, ``"bottom"`` or ``"left"``.
        p0, p1: the side's end points (its corners), ``(x, y)`` in image pixels.
        length_px: the side's length (px).
        angle_deg: the side's angle from the nearer image axis (degrees, signed).
        orientation: ``"vertical"`` or ``"horizontal"`` (the nearer axis).
        straightness_px: RMS distance of the refined edge points inside the ROI's span from
            their fitted line (px).
        roi: ``(x, y, w, h)`` of the square ROI around the side's midpoint (x = column).
        inside: whether the ROI lies inside the image.
        cut: the side borders the unlit surround, not the lit chart (the square is cut by a
            mask there): the side is the mask's edge, never measured.
    """

    name: str
    p0: tuple[float, float]
    p1: tuple[float, float]
    length_px: float
    angle_deg: float
    orientation: str
    straightness_px: float
    roi: tuple[int, int, int, int]
    inside: bool
    cut: bool = False

    def crop(self, image: np.ndarray) -> np.ndarray:
        """The ROI of ``image``, rotated by 90 degrees for a horizontal side (so the edge is
        near-vertical, as :func:`airr.mtf.slanted_edge_mtf` prefers)."""
        x, y, w, h = self.roi
        out = np.asarray(image)[y : y + h, x : x + w]
        return np.ascontiguousarray(np.rot90(out)) if self.orientation == "horizontal" else out


@dataclass(frozen=True)
class ChartSquare:
    """The chart's slanted dark square found in a capture.

    Attributes:
        corners: ``(4, 2)`` corners ``(x, y)`` in image pixels, top-left first, then
            clockwise on screen (top-right, bottom-right, bottom-left).
        edges: the four :class:`SquareEdge` (top, right, bottom, left).
        dark_level: median of the square's interior (image units).
        lit_level: median of the lit chart in a band around the square (image units).
        image_shape: ``(H, W)`` of the image it was found in.
    """

    corners: np.ndarray
    edges: tuple[SquareEdge, ...]
    dark_level: float
    lit_level: float
    image_shape: tuple[int, int]

    @property
    def side_lengths_px(self) -> np.ndarray:
        """``(4,)`` side lengths (px) in :data:`SIDE_NAMES` order."""
        return np.array([e.length_px for e in self.edges])

    @property
    def rois(self) -> list[tuple[int, int, int, int]]:
        return [e.roi for e in self.edges]

    @property
    def cut(self) -> bool:
        """Whether a mask cuts the square (a side borders the unlit surround)."""
        return any(e.cut for e in self.edges)

    @property
    def side_px(self) -> float:
        """The square's side (px): the mean of its four sides; for a cut square the mean of
        the sides that are neither cut nor next to a cut side (those are shortened by the
        cut), NaN if there is none."""
        cut = [e.cut for e in self.edges]
        full = [e.length_px for k, e in enumerate(self.edges) if not (cut[k] or cut[k - 1] or cut[(k + 1) % 4])]
        return float(np.mean(full)) if full else float("nan")


@dataclass
class EdgeMTF:
    """One side's measurement.

    Attributes:
        edge: the side.
        accepted: whether it passed every test of :func:`measure_chart_square`.
        reason: why it was rejected ("" when accepted).
        result: the estimator's :class:`~airr.mtf.MTFResult` (None if it could not run).
    """

    edge: SquareEdge
    accepted: bool
    reason: str = ""
    result: MTFResult | None = None

    def mean_mtf(self, f_max: float) -> float:
        return float("nan") if self.result is None else self.result.mean_mtf(f_max)


@dataclass
class ChartMTF:
    """One capture's MTF from the accepted sides of its chart square.

    Attributes:
        edges: every side's :class:`EdgeMTF` (accepted or not).
        pixel_pitch_mm: the pitch the frequencies are scaled with (mm).
        f_max: the upper frequencies (lp/mm) of the mean MTFs in ``mean_mtf``.
        mean_mtf: ``{f_max: mean over accepted sides of the mean MTF over 0 < f <= f_max}``.
        mean_mtf_stderr: ``{f_max: std / sqrt(n)`` (ddof 1) of those sides; NaN for n < 2}``.
        mtf50, mtf50_stderr: the same for MTF50 (lp/mm).
        warnings: sentences about anything doubtful (rejected sides, estimator warnings).
    """

    edges: list[EdgeMTF]
    pixel_pitch_mm: float
    f_max: tuple[float, ...]
    mean_mtf: dict[float, float]
    mean_mtf_stderr: dict[float, float]
    mtf50: float
    mtf50_stderr: float
    warnings: list[str] = field(default_factory=list)

    @property
    def accepted(self) -> list[EdgeMTF]:
        return [e for e in self.edges if e.accepted]

    @property
    def n_edges(self) -> int:
        return len(self.accepted)


# --- finding ----------------------------------------------------------------------------------


def _stretch_u8(img: np.ndarray) -> np.ndarray:
    hi = float(np.percentile(img, 99.5))
    lo = float(min(np.percentile(img, 0.5), 0.0)) if hi > 0 else float(np.percentile(img, 0.5))
    if hi <= lo:
        hi = lo + 1.0
    v = np.clip((img - lo) / (hi - lo), 0.0, 1.0)
    # a perceptual curve so that Otsu separates the dark classes of a linear image too
    return np.rint(255.0 * np.sqrt(v)).astype(np.uint8)


def _corner_angles_deg(q: np.ndarray) -> np.ndarray:
    out = []
    for i in range(4):
        a, b, c = q[i - 1], q[i], q[(i + 1) % 4]
        u, v = a - b, c - b
        cosang = float(np.dot(u, v) / (np.linalg.norm(u) * np.linalg.norm(v) + 1e-12))
        out.append(math.degrees(math.acos(max(-1.0, min(1.0, cosang)))))
    return np.array(out)


def _order_corners(q: np.ndarray) -> np.ndarray:
    """Top-left first, then clockwise on screen (y down)."""
    c = q.mean(axis=0)
    ang = np.arctan2(q[:, 1] - c[1], q[:, 0] - c[0])
    q = q[np.argsort(ang)]  # increasing angle = clockwise on screen with y down
    start = int(np.argmin(q[:, 0] + q[:, 1]))
    return np.roll(q, -start, axis=0)


def _quad_of(contour: np.ndarray, min_area: float) -> tuple[float, np.ndarray] | None:
    """(area, 4 corners) of a contour that passes the square tests of step 2, else None."""
    area = cv2.contourArea(contour)
    if area < min_area:
        return None
    hull = cv2.convexHull(contour)
    if area / max(cv2.contourArea(hull), 1e-9) < _MIN_SOLIDITY:
        return None
    quad = cv2.approxPolyDP(hull, 0.03 * cv2.arcLength(hull, True), True).reshape(-1, 2).astype(float)
    if len(quad) != 4:
        return None
    sides = np.linalg.norm(quad - np.roll(quad, -1, axis=0), axis=1)
    if sides.max() > _MAX_SIDE_RATIO * sides.min():
        return None
    if np.any(np.abs(_corner_angles_deg(quad) - 90.0) > _MAX_CORNER_DEV_DEG):
        return None
    return area, quad


def _measurable_sides(quad: np.ndarray, counted: np.ndarray | None = None,
                      points: np.ndarray | None = None) -> int:
    """How many sides of ``quad`` are slanted by 1 to 40 degrees from the nearer image axis
    (what :func:`measure_chart_square` accepts). The chart's square is slanted on purpose;
    a display's frame or window beside it is usually square to the camera, and a candidate
    none of whose sides could be measured is no use even when it is the largest.

    Args:
        quad: ``(4, 2)`` corners in order.
        counted: ``(4,)`` bool, the sides to count (a cut side is the mask's edge, never
            measured); None: all four.
        points: ``(N, 2)`` the region's outline: each side's angle is then a line fitted to
            the outline along the side's middle 60 % (the corners of a coarse outline are
            rounded by the blur and its vertices can tilt a side by a degree).
    """
    slants = []
    for k in range(4):
        p0, p1 = quad[k], quad[(k + 1) % 4]
        d = p1 - p0
        if points is not None:
            length = float(np.linalg.norm(d))
            u = d / length
            rel = points - p0
            t = rel @ u / length
            near = points[(t > 0.2) & (t < 0.8) & (np.abs(rel @ np.array([-u[1], u[0]])) < max(3.0, 0.04 * length))]
            if len(near) >= max(5.0, 0.3 * 0.6 * length):  # most of the side's outline: its own line
                d = _fit_line(near.astype(float))[1]
        ang = math.degrees(math.atan2(d[1], d[0])) % 90.0
        slants.append(min(ang, 90.0 - ang))
    ok = (np.array(slants) >= _MIN_SLANT_DEG) & (np.array(slants) <= _MAX_SLANT_DEG)
    return int(np.sum(ok if counted is None else ok & counted))


def _lit_sides(lit: np.ndarray, quad: np.ndarray) -> np.ndarray:
    """``(4,)`` bool: whether lit chart lies just outside each side of ``quad`` (ordered
    corners, side k from corner k to k + 1), sampled along the side's middle 70 %."""
    h, w = lit.shape
    centre = quad.mean(axis=0)
    side = float(np.mean(np.linalg.norm(quad - np.roll(quad, -1, axis=0), axis=1)))
    out = []
    for k in range(4):
        p0, p1 = quad[k], quad[(k + 1) % 4]
        d = (p1 - p0) / np.linalg.norm(p1 - p0)
        nrm = np.array([-d[1], d[0]])
        if np.dot(0.5 * (p0 + p1) - centre, nrm) < 0:
            nrm = -nrm
        t = np.linspace(0.15, 0.85, 32)
        pts = p0[None] + t[:, None] * (p1 - p0)[None] + _CUT_PROBE * side * nrm[None]
        x, y = np.rint(pts[:, 0]).astype(int), np.rint(pts[:, 1]).astype(int)
        ok = (x >= 0) & (x < w) & (y >= 0) & (y < h)
        frac = float(np.mean(lit[y[ok], x[ok]] > 0)) if ok.any() else 0.0
        out.append(ok.mean() > 0.5 and frac >= 0.5)
    return np.array(out)


def _lit_masks(u8: np.ndarray):
    """The lit/dark splits the square is searched in: Otsu's threshold of the whole image,
    then Otsu's threshold of its dark class. The second is for a chart that is dim beside
    lit hardware much brighter than it (a mid-air image is dim, a display's frame in the
    room's light is not): the first threshold then falls between chart and hardware and
    puts the chart in the dark class."""
    t1, lit = cv2.threshold(u8, 0, 255, cv2.THRESH_BINARY + cv2.THRESH_OTSU)
    yield lit
    dark = u8[u8 <= t1]
    if dark.size and int(dark.max()) > int(dark.min()):
        t2, _ = cv2.threshold(np.ascontiguousarray(dark.reshape(1, -1)), 0, 255,
                              cv2.THRESH_BINARY + cv2.THRESH_OTSU)
        if t2 < t1:
            yield ((u8 > t2) * 255).astype(np.uint8)


def _coarse_square(img: np.ndarray) -> tuple[np.ndarray, float, np.ndarray] | None:
    """Corners (full-resolution px) of the best square of the lit chart, the reduction scale
    and ``(4,)`` bool flags of the sides cut by the mask (side k runs from corner k to k + 1).

    Candidates are the holes of every lit component and the cut square of the largest one
    (:func:`_cut_square`), at each split of :func:`_lit_masks`. The best has the most sides
    slanted as the estimator needs (:func:`_measurable_sides`, a cut side not counted), then
    is a hole rather than a cut square, then comes from the earlier split (the same square
    seen at both splits keeps the first's outline), then is the larger."""
    h, w = img.shape
    scale = min(1.0, _WORK_PX / max(h, w))
    small = cv2.resize(img, None, fx=scale, fy=scale, interpolation=cv2.INTER_AREA) if scale < 1 else img
    small = cv2.GaussianBlur(small.astype(np.float32), (0, 0), 1.0)
    min_area = (MIN_ROI_PX * 2 * scale) ** 2
    best: tuple[tuple[int, int, int, float], np.ndarray, np.ndarray] | None = None
    for level, lit in enumerate(_lit_masks(_stretch_u8(small))):
        n, labels, stats, _ = cv2.connectedComponentsWithStats(lit)
        if n < 2:
            continue
        # holes of every lit component, not only the largest: lit hardware beside the chart (a
        # display's frame) may be a component of its own, larger than the chart
        contours, hierarchy = cv2.findContours(lit, cv2.RETR_CCOMP, cv2.CHAIN_APPROX_NONE)
        for i, c in enumerate(contours if hierarchy is not None else ()):
            if hierarchy[0, i, 3] < 0:  # an outer boundary, not a hole
                continue
            found = _quad_of(c, min_area)
            if found is None:
                continue
            key = (_measurable_sides(found[1], points=c.reshape(-1, 2)), 1, -level, found[0])
            if best is None or key > best[0]:
                # hole contours run along the lit pixels around the hole; the hull is about half
                # a reduced pixel outside the dark region, which the refinement removes
                best = (key, _order_corners((found[1] + 0.5) / scale - 0.5), np.zeros(4, bool))
        chart = 1 + int(np.argmax(stats[1:, cv2.CC_STAT_AREA]))
        chart_mask = (labels == chart).astype(np.uint8) * 255
        cut = _cut_square(chart_mask, min_area)
        if cut is None:
            continue
        corners = _order_corners((cut + 0.5) / scale - 0.5)
        flags = ~_lit_sides(chart_mask, corners * scale)
        if not flags.any():  # lit chart on every side: a hole, already a candidate above
            continue
        key = (_measurable_sides(cut, ~flags), 0, -level, float(cv2.contourArea(cut.astype(np.float32))))
        if best is None or key > best[0]:
            best = (key, corners, flags)
    return None if best is None else (best[1], scale, best[2])


def _cut_square(chart_mask: np.ndarray, min_area: float) -> np.ndarray | None:
    """A square cut by the mask (step 2's fallback): 4 corners in reduced px, or None.

    Where the mask cuts the square, the square's dark region runs into the unlit surround and
    is no hole, but it is still a bay of the lit chart: inside the chart's convex hull, with
    lit chart on three sides. Each bay (hull minus chart) is opened with a disc of a fifth of
    its own inscribed radius, which cuts off the thin slivers a torn mask edge leaves along
    the hull; the largest part that passes the square tests of step 2 and has lit chart
    outside at least three of its sides is the square.
    """
    outer, _ = cv2.findContours(chart_mask, cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_NONE)
    if not outer:
        return None
    hull = np.zeros_like(chart_mask)
    cv2.fillPoly(hull, [cv2.convexHull(max(outer, key=cv2.contourArea))], 255)
    bays = ((hull > 0) & (chart_mask == 0)).astype(np.uint8) * 255
    n, labels, stats, _ = cv2.connectedComponentsWithStats(bays)
    best: tuple[float, np.ndarray] | None = None
    for i in range(1, n):
        if stats[i, cv2.CC_STAT_AREA] < min_area:
            continue
        bay = (labels == i).astype(np.uint8) * 255
        radius = float(cv2.distanceTransform(bay, cv2.DIST_L2, 5).max())
        k = 2 * max(1, int(round(0.2 * radius))) + 1
        bay = cv2.morphologyEx(bay, cv2.MORPH_OPEN, cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (k, k)))
        contours, _ = cv2.findContours(bay, cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_NONE)
        for c in contours:
            found = _quad_of(c, min_area)
            if found is None:
                continue
            quad = _order_corners(found[1])
            if int(_lit_sides(chart_mask, quad).sum()) < 3:
                continue
            if best is None or found[0] > best[0]:
                best = (found[0], quad)
    return None if best is None else best[1]


def _bilinear(img: np.ndarray, x: np.ndarray, y: np.ndarray) -> np.ndarray:
    return cv2.remap(img, x.astype(np.float32), y.astype(np.float32), cv2.INTER_LINEAR,
                     borderMode=cv2.BORDER_REPLICATE)


def _fit_line(pts: np.ndarray) -> tuple[np.ndarray, np.ndarray, float]:
    """Total least squares: (centroid, unit direction, RMS residual)."""
    c = pts.mean(axis=0)
    _, _, vt = np.linalg.svd(pts - c, full_matrices=False)
    d = vt[0]
    nrm = np.array([-d[1], d[0]])
    rms = float(np.sqrt(np.mean(((pts - c) @ nrm) ** 2)))
    return c, d, rms


def _intersect(c1: np.ndarray, d1: np.ndarray, c2: np.ndarray, d2: np.ndarray) -> np.ndarray:
    a = np.array([d1, -d2]).T
    t = np.linalg.solve(a, c2 - c1)
    return c1 + t[0] * d1


def square_levels(img: np.ndarray, corners: np.ndarray) -> tuple[float, float]:
    """``(dark, lit)``: the median inside the square shrunk about its centre, and the median of
    a band just outside it (the chart's lit level), for a square given by its corners; what
    the edge checks and the measurement take the square's two levels to be."""
    h, w = img.shape
    c = corners.mean(axis=0)
    side = float(np.mean(np.linalg.norm(corners - np.roll(corners, -1, axis=0), axis=1)))
    x0, x1 = int(max(0, c[0] - 1.2 * side)), int(min(w, c[0] + 1.2 * side + 1))
    y0, y1 = int(max(0, c[1] - 1.2 * side)), int(min(h, c[1] + 1.2 * side + 1))
    sub = img[y0:y1, x0:x1]
    local = (corners - [x0, y0]).astype(np.float32)

    def poly_mask(k: float) -> np.ndarray:
        m = np.zeros(sub.shape, np.uint8)
        q = (c - [x0, y0]) + k * (local - (c - [x0, y0]))
        cv2.fillPoly(m, [np.rint(q).astype(np.int32)], 1)
        return m.astype(bool)

    inner = poly_mask(0.6)
    band = poly_mask(1.45) & ~poly_mask(1.15)
    dark = float(np.median(sub[inner])) if inner.any() else float("nan")
    lit = float(np.median(sub[band])) if band.any() else float("nan")
    return dark, lit


def _side_profiles(smooth: np.ndarray, p0: np.ndarray, p1: np.ndarray, reach: float):
    """Profiles across a side's middle 70 %: ``(base points (n, 2), inward normal, offsets
    s, profiles (n, len(s)))``; bilinear samples of ``smooth`` at ``base + s * normal``."""
    d = (p1 - p0) / np.linalg.norm(p1 - p0)
    nrm = np.array([-d[1], d[0]])
    n_pts = max(16, int(np.linalg.norm(p1 - p0) * 0.7 / 2))
    t = np.linspace(0.15, 0.85, n_pts)
    base = p0[None, :] + t[:, None] * (p1 - p0)[None, :]
    s = np.linspace(-reach, reach, int(4 * reach) + 1)
    xs = base[:, 0:1] + s[None, :] * nrm[0]
    ys = base[:, 1:2] + s[None, :] * nrm[1]
    return base, nrm, s, _bilinear(smooth, xs, ys)


def _crossings(base: np.ndarray, nrm: np.ndarray, s: np.ndarray, prof: np.ndarray, level) -> np.ndarray:
    """``(m, 2)`` points where each profile crosses ``level`` (a number, or one per profile);
    a profile with no clean single crossing (noise, a feature) gives none."""
    pts = []
    for j in range(len(prof)):
        lv = level if np.ndim(level) == 0 else level[j]
        above = prof[j] > lv
        flips = np.nonzero(above[1:] != above[:-1])[0]
        if len(flips) != 1:
            continue
        i = flips[0]
        f0, f1 = prof[j, i] - lv, prof[j, i + 1] - lv
        si = s[i] + (s[i + 1] - s[i]) * f0 / (f0 - f1)
        pts.append(base[j] + si * nrm)
    return np.array(pts).reshape(-1, 2)


def _own_middles(prof: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Each profile's own middle level and range, from the medians of its two ends."""
    q = max(2, prof.shape[1] // 8)
    a, b = np.median(prof[:, :q], axis=1), np.median(prof[:, -q:], axis=1)
    return 0.5 * (a + b), np.abs(b - a)


def _chart_like(rng: np.ndarray, span: float) -> np.ndarray:
    """Profiles whose own range is within a factor 1.5 of the square's and chart's: ghost
    light shifts both levels, while a profile whose end reaches something else (a display's
    frame ten times brighter than a dim chart, beside the square) has a range far from it
    and keeps the common middle."""
    return (rng >= span / 1.5) & (rng <= 1.5 * span)


def _own_levels(prof: np.ndarray, mid: float, span: float) -> np.ndarray | None:
    """The levels to cut a side's profiles at, one per profile, where the common ``mid`` is
    too far from the chart-like profiles' own middles (:data:`_OWN_LEVELS_BEYOND`, at their
    90th percentile); None where it is not (the side keeps ``mid``)."""
    own, rng = _own_middles(prof)
    like = _chart_like(rng, span)
    if like.sum() < 8 or np.percentile(np.abs(mid - own[like]) / rng[like], 90) <= _OWN_LEVELS_BEYOND:
        return None
    return np.where(like, own, mid)


def find_chart_square(image: np.ndarray, *, roi_size_px: int = 128,
                      corners: np.ndarray | None = None) -> ChartSquare:
    """Find the chart's slanted dark square and one ROI per side (method: module docstring).

    Args:
        image: ``(H, W)`` capture, linear intensities (any numeric type), bright chart.
        roi_size_px: wanted side of each square edge ROI (px); it is reduced to 60 % of the
            shortest side of the square if that is smaller (no corner inside an ROI).
        corners: ``(4, 2)`` approximate corners (top-left first, clockwise on screen) of an
            uncut square to refine instead of searching (step 3 only): a square already
            found in another view of the same photo, mapped through a homography. A second
            search there can split an unevenly lit square where the first did not.

    Returns:
        :class:`ChartSquare` with sub-pixel corners and the four edge ROIs.

    Raises:
        ValueError: for a bad image (as :func:`airr.mtf.slanted_edge_mtf`), ``roi_size_px``
            under 16, or when no dark square enclosed by lit chart (nor one cut by the mask)
            is found (the message says what was looked for), or when the square is too small
            for a 16 px ROI.
    """
    img = check_roi_array(_API, image)
    if isinstance(roi_size_px, bool) or int(roi_size_px) != roi_size_px or roi_size_px < MIN_ROI_PX:
        raise ValueError(f"{_API}: roi_size_px must be an integer of at least {MIN_ROI_PX}; got {roi_size_px!r}.")
    h, w = img.shape
    if corners is not None:
        corners = np.asarray(corners, dtype=float)
        if corners.shape != (4, 2) or not np.all(np.isfinite(corners)):
            raise ValueError(f"{_API}: corners must be a finite (4, 2) array; got shape {corners.shape}.")
        # full resolution: the profiles' reach is what a search of this image would use
        scale, cut = min(1.0, _WORK_PX / max(h, w)), np.zeros(4, bool)
    else:
        found = _coarse_square(img)
        if found is None:
            raise ValueError(
                f"{_API}: no chart square found in the {w} x {h} image: looked for a dark 4-sided "
                "region enclosed by lit chart on every side, or on three sides where a mask cuts it "
                "(solidity >= 0.95, sides within 1.5x, corners 90 +- 25 deg); give an roi"
            )
        corners, scale, cut = found
    dark, lit = square_levels(img, corners)
    smooth = cv2.GaussianBlur(img.astype(np.float32), (0, 0), 1.0)
    mid = 0.5 * (dark + lit)
    # profile half-length (px): the coarse outline follows Otsu's level, not the middle level,
    # so on a blurred edge it can sit a tenth of the side inside the square
    coarse_side = float(np.median(np.linalg.norm(corners - np.roll(corners, -1, axis=0), axis=1)))
    reach = max(8.0, 3.0 / scale, 0.12 * coarse_side)
    lines = []
    side_pts: list[np.ndarray] = []
    for k in range(4):
        base, nrm, s, prof = _side_profiles(smooth, corners[k], corners[(k + 1) % 4], reach)
        if cut[k]:  # the mask's edge, not a chart edge: the coarse outline's side is kept
            lines.append(_fit_line(base))
            side_pts.append(base)
            continue
        pts = _crossings(base, nrm, s, prof, mid)
        if len(pts) < 8:
            raise ValueError(
                f"{_API}: the {SIDE_NAMES[k]} side of the square found at corners "
                f"{np.round(corners).astype(int).tolist()} has no clean edge profile; give an roi"
            )
        lines.append(_fit_line(pts))
        side_pts.append(pts)
    refined = np.array([_intersect(*lines[k - 1][:2], *lines[k][:2]) for k in range(4)])
    # uneven levels (ghost light): where the middle of the square's and the chart's levels
    # is far from the profiles' own middles, it crosses the side on a shoulder of its edge;
    # such a side is cut at each profile's own middle instead, twice (profiles centred on
    # the line found before). Not on a cut square: its sides next to the cut run into the
    # mask's blur, whose levels are not the chart's.
    own_sides = []
    for k in range(4) if not cut.any() else ():
        base, nrm, s, prof = _side_profiles(smooth, refined[k], refined[(k + 1) % 4], reach)
        level = _own_levels(prof, mid, lit - dark)
        if level is None:
            continue
        own_sides.append(k)
        p0, p1 = refined[k], refined[(k + 1) % 4]
        for _ in range(2):
            pts = _crossings(base, nrm, s, prof, level)
            if len(pts) < 8:
                break
            lines[k], side_pts[k] = _fit_line(pts), pts
            c, d = lines[k][:2]
            p0, p1 = c + ((p0 - c) @ d) * d, c + ((p1 - c) @ d) * d  # the ends, on the new line
            base, nrm, s, prof = _side_profiles(smooth, p0, p1, reach)
            own, rng = _own_middles(prof)
            level = np.where(_chart_like(rng, lit - dark), own, mid)
    if own_sides:
        refined = np.array([_intersect(*lines[k - 1][:2], *lines[k][:2]) for k in range(4)])
    corners = refined  # corner k is where sides k - 1 and k meet: the order is kept

    def straightness(k: int, m: np.ndarray, size: int) -> float:
        # over the span the ROI sees (a gentle bow of the whole side is not a torn edge, and
        # the estimator fits a line per ROI)
        p0, p1 = corners[k], corners[(k + 1) % 4]
        along = (side_pts[k] - m) @ ((p1 - p0) / np.linalg.norm(p1 - p0))
        near = side_pts[k][np.abs(along) <= size / 2]
        return _fit_line(near)[2] if len(near) >= 8 else lines[k][2]

    return _square_at(img, corners, roi_size_px, cut, straightness, f"{_API}: the square found")


def chart_square_at(image: np.ndarray, corners: np.ndarray, *, roi_size_px: int = 128) -> ChartSquare:
    """The chart square at ``corners`` given by hand, as :func:`find_chart_square` returns an
    uncut square it found, without its search and refinement: ghost light can leave the
    common middle of the square's and the chart's levels off a side's profiles, which the
    refinement needs. Its ROIs are placed as the finder places them, its levels are
    :func:`square_levels`', and each side's straightness is 0 (a given side is a line; the
    estimator fits the edge inside its ROI).

    Args:
        image: ``(H, W)`` linear image (a photo or a rectified window).
        corners: ``(4, 2)`` corners ``(x, y)``, top-left first, then clockwise on screen.
        roi_size_px: wanted ROI side (px), reduced to 60 % of the shortest side.

    Raises:
        ValueError: the square is too small for a 16 px ROI.
    """
    img = np.asarray(image, dtype=np.float64)
    c = np.asarray(corners, dtype=float)
    return _square_at(img, c, roi_size_px, np.zeros(4, bool), lambda k, m, size: 0.0,
                      "airr.mtf.chart.chart_square_at(): the square given")


def _square_at(img: np.ndarray, corners: np.ndarray, roi_size_px: int, cut: np.ndarray,
               straightness: Callable[[int, np.ndarray, int], float], which: str) -> ChartSquare:
    """The :class:`ChartSquare` at final ``corners``: one ROI per side (``roi_size_px``, at
    most 60 % of the shortest side) centred on it, moved off a cut neighbour, and its levels."""
    h, w = img.shape
    dark, lit = square_levels(img, corners)
    sides = np.linalg.norm(corners - np.roll(corners, -1, axis=0), axis=1)
    size = int(min(roi_size_px, math.floor(0.6 * sides.min())))
    if size < MIN_ROI_PX:
        raise ValueError(
            f"{which} has sides of {sides.min():.0f} px; an edge ROI needs "
            f"{MIN_ROI_PX} px within 60 % of a side"
        )
    edges = []
    for k in range(4):
        p0, p1 = corners[k], corners[(k + 1) % 4]
        dx, dy = p1 - p0
        vertical = abs(dy) >= abs(dx)
        ang = math.degrees(math.atan2(dx, dy) if vertical else math.atan2(dy, dx))
        ang = (ang + 90.0) % 180.0 - 90.0
        m = 0.5 * (p0 + p1)
        if not cut[k] and (cut[k - 1] or cut[(k + 1) % 4]):
            # next to the cut: a quarter ROI away from the cut end (the mask's blurred edge
            # bends the side there), keeping 0.2 ROI from the uncut corner
            away = (p1 - p0) / sides[k] * (1.0 if cut[k - 1] else -1.0)
            m = m + max(0.0, min(0.25 * size, 0.5 * sides[k] - 0.7 * size)) * away
        x, y = int(round(m[0] - size / 2)), int(round(m[1] - size / 2))
        edges.append(
            SquareEdge(
                name=SIDE_NAMES[k],
                p0=(float(p0[0]), float(p0[1])),
                p1=(float(p1[0]), float(p1[1])),
                length_px=float(sides[k]),
                angle_deg=float(ang),
                orientation="vertical" if vertical else "horizontal",
                straightness_px=float(straightness(k, m, size)),
                roi=(x, y, size, size),
                inside=x >= 0 and y >= 0 and x + size <= w and y + size <= h,
                cut=bool(cut[k]),
            )
        )
    return ChartSquare(corners=corners, edges=tuple(edges), dark_level=dark, lit_level=lit, image_shape=(h, w))


# --- measuring --------------------------------------------------------------------------------


def measure_chart_square(
    image: np.ndarray,
    square: ChartSquare,
    pixel_pitch_mm: float,
    *,
    f_max: tuple[float, ...] = (1.0, 0.6),
    max_straightness_px: float = 1.0,
    level_tolerance: float = 0.25,
    min_dark_fraction: float = 0.5,
    min_contrast: float = 2.0,
    min_angle_deg: float = _MIN_SLANT_DEG,
    max_angle_deg: float = _MAX_SLANT_DEG,
    horizontal_pitch_mm: float | None = None,
    vertical_pitch_mm: float | None = None,
) -> ChartMTF:
    """Measure the four sides of a chart square and combine the accepted ones.

    Args:
        image: ``(H, W)`` linear capture the square was found in.
        square: from :func:`find_chart_square` on ``image``.
        pixel_pitch_mm: pixel pitch at the mid-air image plane (mm); frequencies in lp/mm.
        f_max: upper frequencies (lp/mm) of the mean MTFs to report (the paper's 1.0 first).
        max_straightness_px: largest accepted RMS residual of a side from its line (px).
        level_tolerance: how far (fraction of lit - dark) an ESF plateau may be from the
            square's dark level or the chart's lit level.
        min_dark_fraction: the dark plateau must be at least this fraction of the square's
            level: the unlit surround beyond a mask or a bezel is darker than the chart's
            printed black seen through the display, which the range test cannot tell apart.
        min_contrast: smallest accepted ``bright / dark`` plateau ratio.
        min_angle_deg, max_angle_deg: accepted edge angles from the nearer axis.
        horizontal_pitch_mm: the pitch along the image's x axis, across near-vertical sides
            (mm), where it differs from ``pixel_pitch_mm`` (an oblique view foreshortened
            horizontally and left unrectified: ``pitch / cos(angle)``); None: ``pixel_pitch_mm``.
        vertical_pitch_mm: the same along the y axis, across near-horizontal sides (a view
            foreshortened vertically).

    Returns:
        :class:`ChartMTF`: per-side results and the combined mean MTF with its uncertainty.

    Raises:
        ValueError: a bad pitch or ``f_max``, or an ``image`` of another shape than the
            square was found in.
    """
    pitch = check_pixel_pitch(_MEASURE_API, pixel_pitch_mm)
    h_pitch = pitch if horizontal_pitch_mm is None else check_pixel_pitch(_MEASURE_API, horizontal_pitch_mm)
    v_pitch = pitch if vertical_pitch_mm is None else check_pixel_pitch(_MEASURE_API, vertical_pitch_mm)
    f_max = tuple(float(f) for f in f_max)
    if not f_max or any(not (math.isfinite(f) and f > 0) for f in f_max):
        raise ValueError(f"{_MEASURE_API}: f_max must be positive frequencies (lp/mm); got {f_max!r}.")
    img = np.asarray(image, dtype=np.float64)
    if img.shape != tuple(square.image_shape):
        raise ValueError(
            f"{_MEASURE_API}: image shape {img.shape} differs from the {tuple(square.image_shape)} "
            "image the square was found in."
        )
    span = square.lit_level - square.dark_level
    results: list[EdgeMTF] = []
    warnings: list[str] = []
    for k, edge in enumerate(square.edges):
        # next to a cut the side bends into the mask's blur, so its line's angle is not the
        # angle inside its ROI: the estimator's own angle is tested instead
        by_cut = square.edges[k - 1].cut or square.edges[(k + 1) % 4].cut
        if edge.cut:
            results.append(EdgeMTF(edge, False, "it borders the unlit surround, not the lit chart (the mask "
                                                "cuts the square there): the mask's edge, not the chart's"))
            continue
        if not edge.inside:
            results.append(EdgeMTF(edge, False, f"its ROI {list(edge.roi)} is not inside the image"))
            continue
        if not edge.straightness_px <= max_straightness_px:
            results.append(EdgeMTF(edge, False, f"straightness residual {edge.straightness_px:.2f} px > "
                                                f"{max_straightness_px:g} px (not a straight edge)"))
            continue
        if not by_cut and not min_angle_deg <= abs(edge.angle_deg) <= max_angle_deg:
            results.append(EdgeMTF(edge, False, f"edge angle {edge.angle_deg:.2f} deg outside "
                                                f"{min_angle_deg:g}..{max_angle_deg:g} deg"))
            continue
        try:
            res = slanted_edge_mtf(edge.crop(img), h_pitch if edge.orientation == "vertical" else v_pitch)
        except ValueError as exc:
            results.append(EdgeMTF(edge, False, f"the estimator refused it: {exc}"))
            continue
        if by_cut and not min_angle_deg <= abs(res.edge_angle_deg) <= max_angle_deg:
            results.append(EdgeMTF(edge, False, f"edge angle {res.edge_angle_deg:.2f} deg (in its ROI) outside "
                                                f"{min_angle_deg:g}..{max_angle_deg:g} deg", res))
            continue
        lo, hi = res.levels
        reason = ""
        if abs(lo - square.dark_level) > level_tolerance * span:
            reason = (f"its dark plateau {lo:.4g} is not the square's level {square.dark_level:.4g} "
                      f"(tolerance {level_tolerance:g} of the range)")
        elif lo < min_dark_fraction * square.dark_level:
            reason = (f"its dark plateau {lo:.4g} is below {min_dark_fraction:g} x the square's level "
                      f"{square.dark_level:.4g}: the unlit surround or a bezel, not the square")
        elif abs(hi - square.lit_level) > level_tolerance * span:
            reason = (f"its bright plateau {hi:.4g} is not the lit chart's level {square.lit_level:.4g} "
                      f"(tolerance {level_tolerance:g} of the range)")
        elif not hi > min_contrast * max(lo, 1e-12):
            reason = f"contrast {hi / max(lo, 1e-12):.2f} < {min_contrast:g}"
        results.append(EdgeMTF(edge, not reason, reason, res))
        if not reason and res.warnings:
            warnings.extend(f"{edge.name} edge: {w}" for w in res.warnings)
    for r in results:
        if not r.accepted:
            warnings.append(f"{r.edge.name} edge rejected: {r.reason}")
    ok = [r for r in results if r.accepted]
    means: dict[float, float] = {}
    errs: dict[float, float] = {}
    for f in f_max:
        vals = np.array([r.mean_mtf(f) for r in ok])
        means[f] = float(vals.mean()) if len(vals) else float("nan")
        errs[f] = standard_error(vals)
    m50 = np.array([r.result.mtf50 for r in ok]) if ok else np.array([])
    m50 = m50[np.isfinite(m50)]
    mtf50 = float(m50.mean()) if len(m50) else float("nan")
    mtf50_err = standard_error(m50)
    if len(ok) < 2:
        warnings.append(f"only {len(ok)} edge(s) accepted: the capture's uncertainty cannot be estimated "
                        "from the spread between edges")
    return ChartMTF(results, pitch, f_max, means, errs, mtf50, mtf50_err, warnings)
