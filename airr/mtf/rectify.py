"""Rectifying an oblique capture to image-plane coordinates with the chart square's shape.

At an observation angle theta the camera sees the mid-air image plane foreshortened (by about
cos theta across the rotation axis, plus perspective). The chart's square is a square in the
image plane, so the homography that maps its four corners onto a square gives image-plane
coordinates (up to a similarity). :func:`rectify_chart` takes the target square's side from
the two near-vertical sides (the camera turns about the image's vertical axis, so these are
not foreshortened: a rectified pixel keeps the photo's pitch at the image plane) and its
rotation from the mean edge angle, and warps a window around the square with
``kornia.geometry.transform.warp_perspective`` (bicubic).

Resampling blurs a little. Measured on three real 0-degree photos (0.0453 mm pitch, where
1 lp/mm is 0.045 cycles/px), rectifying moved the mean MTF (f <= 1 lp/mm) by -0.0002 to
+0.0009 (docs/real-captures.md), well inside the spread between edges; captures at 0 degrees
are nevertheless measured unwarped.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import torch

from airr.mtf.chart import ChartSquare

__all__ = ["RectifiedChart", "rectify_chart"]

_API = "airr.mtf.rectify_chart()"


@dataclass(frozen=True)
class RectifiedChart:
    """A window of a capture warped to image-plane coordinates.

    Attributes:
        image: ``(Hr, Wr)`` float64 rectified window.
        homography: ``(3, 3)`` map from photo pixels ``(x, y, 1)`` to rectified pixels.
        side_px: the square's side in the rectified window (px).
    """

    image: np.ndarray
    homography: np.ndarray
    side_px: float

    def to_photo(self, points: np.ndarray) -> np.ndarray:
        """``(N, 2)`` rectified ``(x, y)`` points mapped back to photo pixels."""
        p = np.c_[np.asarray(points, dtype=float), np.ones(len(points))] @ np.linalg.inv(self.homography).T
        return p[:, :2] / p[:, 2:3]

    def roi_to_photo(self, roi: tuple[int, int, int, int]) -> list[int]:
        """The bounding box ``[x, y, w, h]`` in the photo of a rectified ROI."""
        x, y, w, h = roi
        q = self.to_photo(np.array([[x, y], [x + w, y], [x + w, y + h], [x, y + h]], dtype=float))
        x0, y0 = np.floor(q.min(axis=0)).astype(int)
        x1, y1 = np.ceil(q.max(axis=0)).astype(int)
        return [int(x0), int(y0), int(x1 - x0), int(y1 - y0)]


def _square_homography(square: ChartSquare, margin: float = 0.75) -> tuple[np.ndarray, tuple[int, int], float]:
    """The homography taking the found quadrilateral onto a square, in a window around it.

    Args:
        square: the square found in the photo.
        margin: window border around the square, in units of its side.

    Returns:
        ``(H (3, 3) photo -> window, (height, width) of the window, side (px))``.
    """
    c = np.asarray(square.corners, dtype=float)
    sides = square.side_lengths_px
    vertical = [i for i, e in enumerate(square.edges) if e.orientation == "vertical"]
    side = float(np.mean(sides[vertical])) if vertical else float(np.mean(sides))
    # rotation: mean of the four sides' directions taken modulo 90 degrees
    ang = []
    for k in range(4):
        d = c[(k + 1) % 4] - c[k]
        ang.append(math.atan2(d[1], d[0]) - k * math.pi / 2)
    phi = math.atan2(np.mean(np.sin(ang)), np.mean(np.cos(ang)))
    n = int(math.ceil(side * (1 + 2 * margin)))
    centre = np.array([n / 2.0, n / 2.0])
    unit = np.array([[-0.5, -0.5], [0.5, -0.5], [0.5, 0.5], [-0.5, 0.5]]) * side
    rot = np.array([[math.cos(phi), -math.sin(phi)], [math.sin(phi), math.cos(phi)]])
    dst = centre + unit @ rot.T
    import kornia.geometry.transform as kgt

    hom = kgt.get_perspective_transform(
        torch.as_tensor(c, dtype=torch.float64)[None], torch.as_tensor(dst, dtype=torch.float64)[None]
    )[0].numpy()
    return hom, (n, n), side


def rectify_chart(image: np.ndarray, square: ChartSquare, *, margin: float = 0.75) -> RectifiedChart:
    """Warp a window around the chart square so that the square becomes a square.

    Args:
        image: ``(H, W)`` linear capture.
        square: from :func:`airr.mtf.find_chart_square` on ``image``.
        margin: lit border kept around the square, in units of its side (> 0).

    Returns:
        :class:`RectifiedChart`; find the square again in ``.image`` to measure it.

    Raises:
        ValueError: ``image`` is not the shape the square was found in, or a bad margin.
    """
    import kornia.geometry.transform as kgt

    img = np.asarray(image, dtype=np.float64)
    if img.shape != tuple(square.image_shape):
        raise ValueError(f"{_API}: image shape {img.shape} differs from the square's {tuple(square.image_shape)}.")
    if not (isinstance(margin, (int, float)) and 0 < margin <= 5):
        raise ValueError(f"{_API}: margin must be in (0, 5] (units of the square's side); got {margin!r}.")
    hom, (hh, ww), side = _square_homography(square, margin)
    # warp only the part of the photo the window needs (kornia samples the whole input)
    inv = np.linalg.inv(hom)
    box = np.array([[0, 0, 1], [ww, 0, 1], [ww, hh, 1], [0, hh, 1]], dtype=float) @ inv.T
    box = box[:, :2] / box[:, 2:3]
    h, w = img.shape
    x0, y0 = np.clip(np.floor(box.min(axis=0)).astype(int) - 4, 0, [w, h])
    x1, y1 = np.clip(np.ceil(box.max(axis=0)).astype(int) + 4, 0, [w, h])
    shift = np.array([[1.0, 0, x0], [0, 1.0, y0], [0, 0, 1.0]])
    sub = torch.as_tensor(np.ascontiguousarray(img[y0:y1, x0:x1]), dtype=torch.float64)[None, None]
    m = torch.as_tensor(hom @ shift, dtype=torch.float64)[None]
    out = kgt.warp_perspective(sub, m, dsize=(hh, ww), mode="bicubic", padding_mode="border", align_corners=True)
    return RectifiedChart(image=out[0, 0].numpy(), homography=hom, side_px=side)
