"""Where a source image's texels sit in the mid-air image plane (airr.scene)."""
from __future__ import annotations

import warnings

import numpy as np
import pytest

import airr
from airr.scene import SourceTexelGrid, cell_centres_mm, source_texel_grid
from airr.scene import DisplayEdgeWarning, SceneConfig, edge_source_image, midair_pixel_centres_mm


def test_cell_centres():
    assert cell_centres_mm(4.0, 4) == pytest.approx([-1.5, -0.5, 0.5, 1.5])
    assert cell_centres_mm(1.0, 1) == pytest.approx([0.0])
    with pytest.raises(ValueError, match=r"airr.scene.cell_centres_mm\(\): n=0 must be an integer >= 1"):
        cell_centres_mm(1.0, 0)
    with pytest.raises(ValueError, match=r"extent_mm=-2.0 must be positive and finite"):
        cell_centres_mm(-2.0, 3)


def test_grid_layout_and_index():
    scene = SceneConfig(display_size_mm=8.0)
    grid = source_texel_grid(scene, (4, 8))  # 2 mm rows, 1 mm columns
    assert grid == SourceTexelGrid(8.0, 4, 8)
    assert grid.texel_mm == (2.0, 1.0)
    assert grid.x_mm == pytest.approx(np.arange(8) - 3.5)  # columns along +x
    assert grid.y_mm == pytest.approx([3.0, 1.0, -1.0, -3.0])  # row 0 at +y
    rows, cols = grid.index_of(grid.x_mm[None, :], grid.y_mm[:, None])
    assert np.allclose(rows, np.arange(4)[:, None]) and np.allclose(cols, np.arange(8)[None, :])
    img = grid.evaluate(lambda x, y: x + 10 * y)
    assert img.shape == (4, 8) and img.dtype == np.float32 and img[0, 0] == pytest.approx(-3.5 + 30)
    assert source_texel_grid(scene).rows == scene.source_texture_resolution
    # the view's texels: centres inside a centred 4 mm square
    r, c = grid.view_slices(4.0)
    assert (r, c) == (slice(1, 3), slice(2, 6))
    for bad in (1, (3, 0), (2, 2, 2), 2.5):
        with pytest.raises(ValueError, match=r"airr.scene.source_texel_grid\(\): shape="):
            source_texel_grid(scene, bad)
    with pytest.raises(ValueError, match=r"no texel centre lies inside a 0.5 mm view"):
        grid.view_slices(0.5)


def test_pixels_and_the_edge_texture_use_the_same_rule():
    scene = SceneConfig(image_size_mm=6.4, resolution=32)
    x, y = midair_pixel_centres_mm(scene)
    assert x == pytest.approx(cell_centres_mm(6.4, 32)) and y == pytest.approx(-x)
    # the edge texture is the bright fraction across x cos(theta) - y sin(theta) = 0 on the grid
    small = scene.replace(display_size_mm=16.0, source_texture_resolution=160)
    tex = edge_source_image(small)
    g = source_texel_grid(small)
    th = np.radians(small.edge_angle_deg)
    d = g.x_mm[None, :] * np.cos(th) - g.y_mm[:, None] * np.sin(th)
    assert np.all(tex[d > 0.2] == small.bright_level) and np.all(tex[d < -0.2] == small.dark_level)


@pytest.mark.parametrize("view", ["direct", "midair"])
def test_a_texel_images_where_the_grid_puts_it(view):
    """A bright 2 x 2 texel block, placed with index_of, lands at its (x, y) in the image
    (pixel centres from midair_pixel_centres_mm) within 0.005 mm (Monte Carlo scatter of the
    centroid at 256 spp: about 0.002 mm; half a texel off would be 0.05 mm)."""
    scene = SceneConfig(image_size_mm=3.2, resolution=32, spp=256, display_size_mm=6.4, diffraction=False,
                        ray_shift=False)
    grid = source_texel_grid(scene, 64)  # 0.1 mm texels, the pixel pitch
    x0, y0 = 0.7, -0.4  # a texel corner: the block's centre
    row, col = grid.index_of(x0, y0)
    r, c = int(np.floor(row)), int(np.floor(col))
    src = np.zeros((64, 64), np.float32)
    src[r : r + 2, c : c + 2] = 1.0
    assert grid.y_mm[r : r + 2].mean() == pytest.approx(y0) and grid.x_mm[c : c + 2].mean() == pytest.approx(x0)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DisplayEdgeWarning)
        img = (airr.render_source(scene, source=src) if view == "direct"
               else airr.render_midair(scene, 600.0, 0.2, 0.8, source=src)).numpy().astype(np.float64)
    px, py = midair_pixel_centres_mm(scene)
    w = img.sum()
    assert w > 0
    cx, cy = (img.sum(axis=0) * px).sum() / w, (img.sum(axis=1) * py).sum() / w
    assert cx == pytest.approx(x0, abs=0.005) and cy == pytest.approx(y0, abs=0.005), (cx, cy)
