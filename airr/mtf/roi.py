"""Finding a slanted-edge region in a larger capture (OpenCV: Canny + probabilistic Hough)."""
from __future__ import annotations

import math
from dataclasses import dataclass

import cv2
import numpy as np

from airr.mtf._common import MIN_ROI_PX, check_roi_array

__all__ = ["EdgeROI", "find_edge_roi"]

_API = "airr.find_edge_roi()"


@dataclass(frozen=True)
class EdgeROI:
    """A square region around one straight slanted edge.

    Attributes:
        top, left: the ROI's first row and column in the capture (px).
        size: side of the square ROI (px).
        angle_deg: the edge's angle from the nearer image axis, as the Hough segment gives it.
        orientation: ``"vertical"`` or ``"horizontal"`` (which axis the edge is near).
        segment: ``(x0, y0, x1, y1)`` of the detected segment in the capture (px).
    """

    top: int
    left: int
    size: int
    angle_deg: float
    orientation: str
    segment: tuple[int, int, int, int]

    @property
    def slices(self) -> tuple[slice, slice]:
        return slice(self.top, self.top + self.size), slice(self.left, self.left + self.size)

    def crop(self, image: np.ndarray) -> np.ndarray:
        """The ROI of ``image`` (a view)."""
        return np.asarray(image)[self.slices]


def _to_uint8(img: np.ndarray) -> np.ndarray:
    lo, hi = np.percentile(img, [0.5, 99.5])
    if hi <= lo:
        hi = lo + 1.0
    return np.clip((img - lo) * (255.0 / (hi - lo)), 0, 255).astype(np.uint8)


def find_edge_roi(
    image: np.ndarray,
    size: int = 128,
    *,
    min_angle_deg: float = 2.0,
    max_angle_deg: float = 40.0,
) -> EdgeROI:
    """Find the strongest straight slanted edge in a capture and a square ROI around it.

    Canny edges of the contrast-stretched, lightly smoothed image; the probabilistic Hough
    transform gives line segments; among those at ``min_angle_deg`` to ``max_angle_deg``
    from the nearer image axis whose contrast (3 px either side) is at least 10x the pixel
    noise, the one with the largest length x contrast wins.
    The ROI is centred on the segment's midpoint, no larger than the segment's extent along
    its axis (so the edge crosses the whole ROI) and shifted to lie inside the capture.

    Args:
        image: ``(H, W)`` capture (any numeric type), linear or not.
        size: wanted side of the square ROI (px); smaller if the edge or the capture is.
        min_angle_deg, max_angle_deg: accepted edge angles from the nearer axis.

    Returns:
        :class:`EdgeROI`; ``roi.crop(image)`` is ready for :func:`airr.mtf.slanted_edge_mtf`.

    Raises:
        ValueError: for a bad image (as :func:`slanted_edge_mtf`), ``size`` under 16, or when
            no straight edge at an accepted angle and at least 16 px long is found.
    """
    img = check_roi_array(_API, image)
    if int(size) != size or size < MIN_ROI_PX:
        raise ValueError(f"{_API}: size must be an integer of at least {MIN_ROI_PX} px; got {size!r}.")
    h, w = img.shape
    u8 = cv2.GaussianBlur(_to_uint8(img), (0, 0), 1.2)
    smooth = cv2.GaussianBlur(img, (0, 0), 1.2)
    noise = 1.4826 * float(np.median(np.abs(np.diff(img, axis=1)))) / math.sqrt(2.0)
    gx = cv2.Sobel(u8, cv2.CV_32F, 1, 0)
    gy = cv2.Sobel(u8, cv2.CV_32F, 0, 1)
    mag = np.hypot(gx, gy)
    high = max(float(np.percentile(mag, 99.0)) * 0.5, 20.0)
    edges = cv2.Canny(u8, 0.4 * high, high, L2gradient=True)
    min_len = max(MIN_ROI_PX, int(0.25 * min(size, h, w)))
    lines = cv2.HoughLinesP(edges, 1, np.pi / 720, threshold=max(10, min_len // 2),
                            minLineLength=min_len, maxLineGap=4)
    if lines is None:
        raise ValueError(f"{_API}: no straight edge of at least {min_len} px found in the {h} x {w} capture.")
    best = None
    for x0, y0, x1, y1 in np.asarray(lines).reshape(-1, 4):
        dx, dy = float(x1 - x0), float(y1 - y0)
        vertical = abs(dy) >= abs(dx)
        ang = math.degrees(math.atan2(dx, dy) if vertical else math.atan2(dy, dx))
        ang = (ang + 90.0) % 180.0 - 90.0
        if not min_angle_deg <= abs(ang) <= max_angle_deg:
            continue
        length = math.hypot(dx, dy)
        mx, my = 0.5 * (x0 + x1), 0.5 * (y0 + y1)
        # contrast across the edge: smoothed image 3 px either side along the normal
        n = max(int(length), 2)
        nx, ny = -dy / length, dx / length
        px, py = np.linspace(x0, x1, n), np.linspace(y0, y1, n)
        sides = []
        for sgn in (-1.0, 1.0):
            xs = np.clip(np.rint(px + sgn * 3.0 * nx).astype(int), 0, w - 1)
            ys = np.clip(np.rint(py + sgn * 3.0 * ny).astype(int), 0, h - 1)
            sides.append(float(np.mean(smooth[ys, xs])))
        contrast = abs(sides[1] - sides[0])
        if contrast < 10.0 * noise:
            continue
        score = length * contrast
        if best is None or score > best[0]:
            extent = abs(dy) if vertical else abs(dx)  # the segment's span along its axis
            best = (score, vertical, ang, (int(x0), int(y0), int(x1), int(y1)), mx, my, extent)
    if best is None:
        raise ValueError(
            f"{_API}: no straight edge at {min_angle_deg:g} to {max_angle_deg:g} deg from an image axis found "
            f"in the {h} x {w} capture."
        )
    _, vertical, ang, seg, mx, my, extent = best
    side = int(min(size, h, w, math.floor(extent)))
    if side < MIN_ROI_PX:
        raise ValueError(f"{_API}: the best edge spans only {extent:.0f} px; an ROI needs {MIN_ROI_PX} px.")
    top = int(np.clip(round(my - side / 2.0), 0, h - side))
    left = int(np.clip(round(mx - side / 2.0), 0, w - side))
    return EdgeROI(top, left, side, ang, "vertical" if vertical else "horizontal", seg)
