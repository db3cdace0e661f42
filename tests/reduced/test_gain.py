"""The per-pixel retro weight of the reduced model (airr/reduced/gain.py)."""
from __future__ import annotations

import math

import numpy as np
import pytest
import torch

from airr.optics.ray_shift_table import RayShiftTable
from airr.reduced.gain import fresnel_unpolarized, retro_gain_map
from airr.reduced.otf import luminance_factor
from airr.scene import SceneConfig

F64 = torch.float64


def test_fresnel_matches_mitsuba():
    import mitsuba as mi

    from airr.render.variant import ensure_variant

    ensure_variant()
    cos = np.linspace(0.05, 1.0, 40)
    ref, _, _, _ = mi.fresnel(mi.Float(cos), 1.49)
    np.testing.assert_allclose(fresnel_unpolarized(cos, 1.49), np.array(ref), rtol=2e-6, atol=1e-7)
    assert fresnel_unpolarized(1.0, 1.5) == pytest.approx((0.5 / 2.5) ** 2, rel=1e-12)


def test_far_camera_gives_the_tables_normal_incidence_area():
    """A camera 1e6 mm away sees every pixel at normal incidence: the map is flat at
    R_bs T_bs mu A(0, phi) (1 - F0)², A(0, phi) the table's theta = 0 row (about 2/3)."""
    scene = SceneConfig(resolution=8, camera_distance_mm=1e6)
    g = retro_gain_map(scene, 0.8, dtype=F64).numpy()
    row0 = RayShiftTable.load(None).efficiency[0]
    lo, hi = (luminance_factor(scene, 0.8) * 1.5 * row0.min(), luminance_factor(scene, 0.8) * 1.5 * row0.max())
    assert np.all(g >= lo - 1e-12) and np.all(g <= hi + 1e-12)
    assert abs(g.mean() / luminance_factor(scene, 0.8) - 1.0) < 2e-3


def test_without_the_area_term_it_is_the_fresnel_of_each_pixels_ray():
    scene = SceneConfig(resolution=4, effective_area=False, image_size_mm=40.0, camera_distance_mm=100.0)
    g = retro_gain_map(scene, 1.0, dtype=F64).numpy()
    p = scene.pixel_pitch_mm
    x = -20.0 + p * 0.5  # top-left pixel's centre; within the pixel the weight changes by < 1e-4
    cos = 100.0 / math.sqrt(2 * x * x + 100.0**2)
    expected = 0.25 * (1 - fresnel_unpolarized(cos, scene.eta)) ** 2
    assert g[0, 0] == pytest.approx(expected, rel=2e-4)
    assert g[0, 0] < g[1, 1]  # the tilted corner ray reflects more at the coating
    np.testing.assert_allclose(g, g[::-1, ::-1], rtol=1e-12)  # symmetric about the axis


def test_default_scene_falls_off_towards_the_corners():
    """The renderer's bilinear table in theta falls linearly from the axis: 0.05-0.1 % at the
    default view's corners (the difference that the parity test resolves)."""
    g = retro_gain_map(SceneConfig(resolution=64), 0.85, dtype=F64).numpy()
    factor = luminance_factor(SceneConfig(), 0.85)
    assert g[0, 0] < g[31, 31] and g[-1, -1] < g[32, 32]
    assert 3e-4 < 1.0 - g[0, 0] / factor < 3e-3


def test_linear_in_mu_with_gradient():
    scene = SceneConfig(resolution=8)
    mu = torch.tensor(0.7, dtype=F64, requires_grad=True)
    g = retro_gain_map(scene, mu)
    assert g.dtype == F64 and g.shape == (8, 8)
    g.sum().backward()
    np.testing.assert_allclose(float(mu.grad), float(g.sum().detach()) / 0.7, rtol=1e-12)


def test_bad_input():
    with pytest.raises(ValueError, match=r"airr.reduced.retro_gain_map\(\): mu=1.5 out of range"):
        retro_gain_map(SceneConfig(), 1.5)
    with pytest.raises(ValueError, match=r"airr.reduced.retro_gain_map\(\): scene.observation_angle_deg=20.0"):
        retro_gain_map(SceneConfig(observation_angle_deg=20.0), 0.5)
