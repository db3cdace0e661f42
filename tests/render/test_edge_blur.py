"""The blurred source edge (``SceneConfig.edge_blur_mm``) and its MTF (``edge_blur_mtf``).

The fit renders the edge blurred by sigma and multiplies the captures' curves by the blur's
MTF; that is right only if the mid-air image's MTF is the sharp edge's times
exp(-2 pi^2 (sigma cos theta)^2 f^2). Checked here on the texture (a Gaussian CDF across
the edge) and on renders (the ratio of two 1024-spp surrogate curves).
"""
from __future__ import annotations

import math

import numpy as np
import pytest
import torch
from scipy.stats import norm

from airr.fit.losses import frequency_grid
from airr.mtf import slanted_edge_mtf, surrogate_mtf
from airr.render import render_midair
from airr.scene import SceneConfig, edge_blur_mtf, edge_source_image
from airr.scene import source_texel_grid


def test_blurred_texture_is_the_gaussian_cdf_across_the_edge():
    scene = SceneConfig(source_texture_resolution=1024, edge_blur_mm=0.3)
    tex = edge_source_image(scene)
    grid = source_texel_grid(scene, None)
    th = math.radians(scene.edge_angle_deg)
    d = grid.x_mm[None, :] * math.cos(th) - grid.y_mm[:, None] * math.sin(th)
    expected = scene.dark_level + (scene.bright_level - scene.dark_level) * norm.cdf(d / 0.3)
    # the texel ramp (0.12 mm here) convolved in widens sigma by w^2/12 in quadrature: < 0.003
    assert np.abs(tex - expected).max() < 3e-3
    sharp = edge_source_image(SceneConfig(source_texture_resolution=1024))
    far = np.abs(d) > 3.0
    assert np.array_equal(tex[far], sharp[far])  # plateaus untouched (Eq. 8's bright region)


def test_zero_blur_is_the_sharp_ramp_and_negative_blur_is_refused():
    assert np.array_equal(edge_source_image(SceneConfig(source_texture_resolution=256, edge_blur_mm=0.0)),
                          edge_source_image(SceneConfig(source_texture_resolution=256)))
    with pytest.raises(ValueError, match="edge_blur_mm"):
        SceneConfig(edge_blur_mm=-0.1).validate()


def test_blur_mtf_is_gaussian_and_foreshortened():
    f = np.array([0.0, 0.5, 1.0])
    assert np.allclose(edge_blur_mtf(f, 0.2), np.exp(-2 * math.pi**2 * 0.04 * f**2))
    assert np.allclose(edge_blur_mtf(f, 0.2, 60.0), edge_blur_mtf(f, 0.1))
    assert np.array_equal(edge_blur_mtf(f, 0.0), np.ones(3))


@pytest.mark.slow
@pytest.mark.parametrize("angle", [0.0, 30.0])
def test_rendered_mtf_of_the_blurred_edge_is_the_sharp_one_times_the_blur_mtf(angle):
    freqs = frequency_grid(1.0, 10)
    base = SceneConfig(image_size_mm=12.8, resolution=64, floating_distance_mm=50.0, retroreflector_distance_mm=400.0,
                       observation_angle_deg=angle, source_texture_resolution=4096)
    sharp = render_midair(base, 1400.0, 0.5, 0.85, spp=1024, seed=5).double()
    blurred = render_midair(base.replace(edge_blur_mm=0.2), 1400.0, 0.5, 0.85, spp=1024, seed=5).double()
    geometry = slanted_edge_mtf(sharp.numpy(), 0.2).geometry
    m_sharp = surrogate_mtf(sharp, 0.2, frequencies=freqs, geometry=geometry).mtf
    m_blur = surrogate_mtf(blurred, 0.2, frequencies=freqs, geometry=geometry).mtf
    predicted = m_sharp * torch.from_numpy(edge_blur_mtf(freqs.numpy(), 0.2, angle))
    # measured (same seed): 0.0020 (0 deg) and 0.0029 (30 deg) at worst for f <= 1 lp/mm;
    # without the cos(theta) the 30 deg prediction is 0.0126 off
    assert float((m_blur - predicted).abs().max()) < 5e-3
    if angle:
        flat = m_sharp * torch.from_numpy(edge_blur_mtf(freqs.numpy(), 0.2, 0.0))
        assert float((m_blur - flat).abs().max()) > 2.0 * float((m_blur - predicted).abs().max())
