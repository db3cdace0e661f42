"""Where the source texture's texels are, in the mid-air image plane's millimetres.

Convention (the one :func:`airr.render_midair` reads ``source=`` with, and
:mod:`airr.reduced.source` integrates): a source image of ``(rows, cols)`` texels covers the
display square of side D = ``display_size_mm`` in *mid-air-image layout*: column j along +x,
row i along -y (row 0 at the top), texel centres

    x_j = -D/2 + t_x (j + 1/2),   y_i = +D/2 - t_y (i + 1/2),   t = D / (texels per side).

At 0 degrees the plane-symmetric mapping (source display -> mid-air image) is the identity
in these coordinates, so a texel at (x_j, y_i) images onto the mid-air point (x_j, y_i), and
the image's pixel centres are :func:`airr.render.scene.midair_pixel_centres_mm` (the same
cell-centre rule over ``image_size_mm``). :func:`cell_centres_mm` is that rule, once.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Callable

import numpy as np

__all__ = ["SourceTexelGrid", "cell_centres_mm", "source_texel_grid"]


def cell_centres_mm(extent_mm: float, n: int) -> np.ndarray:
    """Centres of ``n`` equal cells tiling ``[-extent/2, extent/2]``, ascending (mm).

    ``-extent/2 + (extent/n) (j + 1/2)`` for j = 0..n-1: texels across the display, pixels
    across the view.

    Raises:
        ValueError: ``n`` not an integer >= 1, or ``extent_mm`` not positive and finite.
    """
    if isinstance(n, bool) or int(n) != n or n < 1:
        raise ValueError(f"airr.render.cell_centres_mm(): n={n!r} must be an integer >= 1.")
    if not (math.isfinite(float(extent_mm)) and float(extent_mm) > 0):
        raise ValueError(f"airr.render.cell_centres_mm(): extent_mm={extent_mm!r} must be positive and finite.")
    step = float(extent_mm) / int(n)
    return -0.5 * float(extent_mm) + step * (np.arange(int(n), dtype=np.float64) + 0.5)


@dataclass(frozen=True)
class SourceTexelGrid:
    """The texel grid of a source image over the display (module docstring: the convention).

    Attributes:
        display_size_mm: D, the display square's side (mm).
        rows, cols: texels along y and x.
    """

    display_size_mm: float
    rows: int
    cols: int

    @property
    def texel_mm(self) -> tuple[float, float]:
        """``(t_y, t_x)``, the texel pitch along y and x (mm)."""
        return self.display_size_mm / self.rows, self.display_size_mm / self.cols

    @property
    def x_mm(self) -> np.ndarray:
        """``(cols,)`` x of the texel columns (mm), ascending."""
        return cell_centres_mm(self.display_size_mm, self.cols)

    @property
    def y_mm(self) -> np.ndarray:
        """``(rows,)`` y of the texel rows (mm), descending (row 0 at +y)."""
        return -cell_centres_mm(self.display_size_mm, self.rows)

    def index_of(self, x_mm: float | np.ndarray, y_mm: float | np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Continuous ``(row, col)`` texel coordinates of points (0 at the first centre)."""
        t_y, t_x = self.texel_mm
        half = 0.5 * self.display_size_mm
        return (half - np.asarray(y_mm, float)) / t_y - 0.5, (np.asarray(x_mm, float) + half) / t_x - 0.5

    def evaluate(self, pattern: Callable[[np.ndarray, np.ndarray], np.ndarray]) -> np.ndarray:
        """``pattern(x, y)`` (mm, broadcast: x ``(1, cols)``, y ``(rows, 1)``) on the texel
        centres, as a float32 ``(rows, cols)`` source image for ``render_midair(source=...)``."""
        out = np.asarray(pattern(self.x_mm[None, :], self.y_mm[:, None]), dtype=np.float32)
        return np.broadcast_to(out, (self.rows, self.cols)).copy()

    def view_slices(self, image_size_mm: float) -> tuple[slice, slice]:
        """``(rows, cols)`` slices of the texels whose centres lie inside a centred square
        view of side ``image_size_mm`` (the mid-air image at 0 degrees)."""
        half = 0.5 * float(image_size_mm) + 1e-9 * self.display_size_mm
        if not (math.isfinite(half) and 0 < half):
            raise ValueError(f"SourceTexelGrid.view_slices(): image_size_mm={image_size_mm!r} must be > 0.")
        r = np.flatnonzero(np.abs(self.y_mm) <= half)
        c = np.flatnonzero(np.abs(self.x_mm) <= half)
        if not (r.size and c.size):
            raise ValueError(
                f"SourceTexelGrid.view_slices(): no texel centre lies inside a {image_size_mm!r} mm view "
                f"(texels of {self.texel_mm[1]:.4g} mm)."
            )
        return slice(int(r[0]), int(r[-1]) + 1), slice(int(c[0]), int(c[-1]) + 1)


def source_texel_grid(scene, shape: int | tuple[int, int] | None = None) -> SourceTexelGrid:
    """The texel grid of a scene's source image.

    Args:
        scene: an :class:`airr.SceneConfig` (its ``display_size_mm``).
        shape: ``(rows, cols)`` of the source image, or one int for a square one; default
            ``scene.source_texture_resolution`` per side (the built-in edge texture).

    Raises:
        ValueError: a shape that is not one or two integers >= 2.
    """
    if shape is None:
        shape = int(scene.source_texture_resolution)
    dims = (shape, shape) if np.ndim(shape) == 0 else tuple(shape)
    if len(dims) != 2:
        raise ValueError(f"airr.render.source_texel_grid(): shape={shape!r} must be (rows, cols) or one int.")
    rows, cols = dims
    for v in (rows, cols):
        if isinstance(v, bool) or int(v) != v or v < 2:
            raise ValueError(f"airr.render.source_texel_grid(): shape={shape!r} must be integers >= 2 (rows, cols).")
    return SourceTexelGrid(float(scene.display_size_mm), int(rows), int(cols))
