"""The analytic truth itself: pixel integrals and MTF formula of the synthetic edges."""
from __future__ import annotations

import numpy as np
import pytest
from scipy import special

from airr.mtf.synthetic import _esf, edge_image, edge_mtf_crossing, edge_mtf_truth


def _supersampled(shape, angle_deg, sigma, n=120):
    """Midpoint rule with n x n sub-samples per pixel (error ~ 1e-6 for sigma >= 0.5 px)."""
    h, w = shape
    phi = np.radians(angle_deg)
    xc, yc = (w - 1) / 2, (h - 1) / 2
    u = (np.arange(n) + 0.5) / n - 0.5
    y, x = np.mgrid[0:h, 0:w].astype(float)
    acc = np.zeros(shape)
    for a in u:
        d = (x[..., None] + u - xc) * np.cos(phi) - (y[..., None] + a - yc) * np.sin(phi)
        acc += special.ndtr(d / sigma).mean(-1)
    return acc / n


@pytest.mark.parametrize("angle_deg, sigma", [(5.0, 0.5), (30.0, 0.5), (12.0, 2.0)])
def test_gaussian_edge_matches_brute_force_pixel_integration(angle_deg, sigma):
    exact = edge_image((24, 24), angle_deg, width_px=sigma, low=0.0, high=1.0)
    # tolerance: the midpoint rule's own error (O(1/n^2), ~1e-6 here), not the closed form's
    assert np.abs(exact - _supersampled((24, 24), angle_deg, sigma)).max() < 3e-6


@pytest.mark.parametrize("psf", ["sinc2", "exponential"])
def test_esf_is_the_integral_of_the_lsf(psf):
    d = np.linspace(-6, 6, 24001)
    e = _esf(d, psf, 1.3)
    lsf = np.sinc(d / 1.3) ** 2 / 1.3 if psf == "sinc2" else np.exp(-np.abs(d) / 1.3) / 2.6
    assert np.abs(np.gradient(e, d) - lsf).max() < 1e-4
    assert 0.0 < e[0] < e[-1] < 1.0


def test_truth_is_one_at_dc_and_has_the_pixel_zeros():
    f = np.array([0.0, 1.0 / np.cos(np.radians(10.0))])
    t = edge_mtf_truth(f, 10.0, width_px=0.5)
    assert t[0] == pytest.approx(1.0)
    assert t[1] == pytest.approx(0.0, abs=1e-12)  # sinc(f cos phi) = 0


def test_horizontal_edge_is_the_transpose_and_polarity_swaps_levels():
    v = edge_image((40, 32), 7.0, width_px=1.0)
    hz = edge_image((32, 40), 7.0, width_px=1.0, orientation="horizontal")
    np.testing.assert_allclose(hz, v.T)
    flipped = edge_image((40, 32), 7.0, width_px=1.0, low=0.9, high=0.1)
    np.testing.assert_allclose(flipped, 1.0 - v, atol=1e-12)


def test_bad_psf_is_refused():
    with pytest.raises(ValueError, match=r"edge_image\(\): unknown psf 'airy'"):
        edge_image(psf="airy")
    with pytest.raises(ValueError, match=r"width_px must be a positive"):
        edge_mtf_truth(np.array([0.1]), 5.0, width_px=-1.0)


def test_mtf50_of_a_pure_gaussian_blur_is_closed_form():
    # at 0 deg the pixel factor is sinc(f); with a tiny width the crossing is the pixel's own
    assert edge_mtf_crossing(0.0, width_px=1e-6) == pytest.approx(0.6033545, abs=1e-6)  # sinc(f) = 0.5
    with pytest.raises(ValueError, match=r"edge_mtf_crossing\(\): level must be in \(0, 1\); got 1.5"):
        edge_mtf_crossing(5.0, level=1.5)
