"""Exact estimator: known answers against the analytic truth, warnings, boundaries, bad input."""
from __future__ import annotations

import numpy as np
import pytest

from airr.mtf import MTFResult, slanted_edge_mtf
from tests.mtf._helpers import edge_image, edge_mtf_truth, max_error_to_nyquist, truth_mtf50


# --- known answers ----------------------------------------------------------------------------

@pytest.mark.parametrize(
    "angle_deg, sigma, orientation, low, high",
    [
        (5.0, 1.0, "vertical", 0.1, 0.9),
        (5.0, 0.5, "horizontal", 0.1, 0.9),
        (12.0, 2.0, "vertical", 0.9, 0.1),     # bright to dark
        (-8.0, 4.0, "horizontal", 0.2, 0.7),   # the other slant direction
        (30.0, 0.5, "vertical", 0.1, 0.9),
    ],
)
def test_noise_free_edges_match_the_analytic_mtf(angle_deg, sigma, orientation, low, high):
    img = edge_image((128, 128), angle_deg, width_px=sigma, orientation=orientation, low=low, high=high)
    r = slanted_edge_mtf(img)
    assert isinstance(r, MTFResult)
    assert r.orientation == orientation
    assert r.edge_angle_deg == pytest.approx(angle_deg, abs=0.02)
    # issue targets: 0.01 worst edge up to Nyquist, 0.25 % median MTF50 (here per edge: 0.5 %)
    assert max_error_to_nyquist(r.frequencies, r.mtf, angle_deg, sigma) < 0.01
    assert r.mtf50 == pytest.approx(truth_mtf50(angle_deg, sigma), rel=5e-3)
    assert r.mtf10 == pytest.approx(truth_mtf50(angle_deg, sigma, level=0.1), rel=5e-3)
    assert r.warnings == []
    assert r.levels[0] == pytest.approx(min(low, high), abs=1e-3)
    assert r.levels[1] == pytest.approx(max(low, high), abs=1e-3)


def test_frequencies_are_in_cycles_per_unit_of_the_pitch():
    img = edge_image((128, 128), 5.0, width_px=1.0)
    r_px = slanted_edge_mtf(img)
    r_mm = slanted_edge_mtf(img, pixel_pitch=0.1)
    np.testing.assert_allclose(r_mm.frequencies, r_px.frequencies / 0.1)
    np.testing.assert_allclose(r_mm.mtf, r_px.mtf)
    assert r_mm.mtf50 == pytest.approx(r_px.mtf50 / 0.1)
    assert r_mm.frequencies[-1] == pytest.approx(10.0)  # 1 cycle/px = 10 lp/mm


def test_mean_mtf_is_the_continuous_mean_of_the_curve():
    # the downstream case: pitch 0.1 mm, mean below 1 lp/mm (= 0.1 cycle/px)
    sigma = 2.0
    r = slanted_edge_mtf(edge_image((128, 128), 5.0, width_px=sigma), pixel_pitch=0.1)
    f = np.linspace(0, 0.1, 2001)
    t = edge_mtf_truth(f, 5.0, width_px=sigma)
    truth = float(np.sum(0.5 * (t[1:] + t[:-1]) * np.diff(f))) / 0.1
    assert r.mean_mtf(1.0) == pytest.approx(truth, abs=2e-3)
    # f_max between grid points: linear interpolation, no jump
    assert abs(r.mean_mtf(1.0001) - r.mean_mtf(1.0)) < 1e-4
    with pytest.raises(ValueError, match=r"MTFResult.mean_mtf\(\): f_max must be in \(0, 10\] .*; got 20"):
        r.mean_mtf(20)


def test_noisy_edge_mtf50_within_one_percent():
    rng = np.random.default_rng(7)
    errs = []
    for angle in (5.0, 11.0, 19.0):
        img = edge_image((128, 128), angle, width_px=1.5, low=0.15, high=0.75, noise_std=0.01, rng=rng)
        r = slanted_edge_mtf(img)
        errs.append(abs(r.mtf50 / truth_mtf50(angle, 1.5) - 1))
    # median target of the issue is 1 %; on three edges allow 1.5 %
    assert np.median(errs) < 0.015


def test_integer_images_and_fit_order_two():
    img = edge_image((96, 96), 6.0, width_px=1.5, low=0.1, high=0.9)
    r16 = slanted_edge_mtf(np.round(img * 65535).astype(np.uint16))
    r = slanted_edge_mtf(img, fit_order=2)
    assert r16.mtf50 == pytest.approx(truth_mtf50(6.0, 1.5), rel=5e-3)
    assert r.mtf50 == pytest.approx(truth_mtf50(6.0, 1.5), rel=5e-3)


def test_polynomial_fit_follows_a_curved_edge():
    # a bowed edge: the line fit smears it, a quadratic fit does not
    h, w = 128, 128
    y, x = np.mgrid[0:h, 0:w].astype(float)
    from scipy import special

    xe = 63.5 + 0.09 * (y - 63.5) + 4.0 * ((y - 63.5) / 63.5) ** 2
    img = 0.1 + 0.8 * special.ndtr((x - xe) / 1.2)
    lin = slanted_edge_mtf(img)
    quad = slanted_edge_mtf(img, fit_order=2)
    assert quad.mtf50 > 1.2 * lin.mtf50


# --- warnings and boundaries ------------------------------------------------------------------

def test_zero_degree_edge_raises_with_the_reason():
    with pytest.raises(ValueError, match=r"slanted_edge_mtf\(\): the edge at -?0.00 deg covers 0.00 pixel phase"):
        slanted_edge_mtf(edge_image((64, 64), 0.0, width_px=1.0))


def test_fewer_rows_than_a_phase_cycle_raises():
    # 2 deg over 16 rows: 15 * tan(2 deg) = 0.52 cycles < 1
    with pytest.raises(ValueError, match=r"covers 0.52 pixel phase cycles over 16 rows; at least one full cycle"):
        slanted_edge_mtf(edge_image((16, 64), 2.0, width_px=1.0))
    # 5 deg over the same 16 rows is 1.3 cycles: fine
    r = slanted_edge_mtf(edge_image((16, 64), 5.0, width_px=1.0))
    assert r.mtf50 == pytest.approx(truth_mtf50(5.0, 1.0), rel=0.02)


def test_45_degree_edge_warns():
    r = slanted_edge_mtf(edge_image((128, 128), 45.0, width_px=1.0))
    assert any("near 45" in w for w in r.warnings)


def test_near_zero_degree_edge_warns():
    r = slanted_edge_mtf(edge_image((128, 128), 1.0, width_px=1.0))
    assert any("near 0" in w for w in r.warnings)


def test_tangent_one_half_warns_about_empty_bins():
    r = slanted_edge_mtf(edge_image((128, 128), np.degrees(np.arctan(0.5)), width_px=1.0))
    assert any("bins near the edge are empty" in w for w in r.warnings)


def test_low_contrast_heavy_noise_and_clipping_warn():
    low = slanted_edge_mtf(edge_image((128, 128), 5.0, width_px=1.0, low=0.5, high=0.6))
    assert any(w.startswith("Low contrast: bright/dark = 1.20:1") for w in low.warnings)
    noisy = slanted_edge_mtf(edge_image((128, 128), 5.0, width_px=1.0, low=0.1, high=0.6,
                                        noise_std=0.02, rng=1))
    assert any(w.startswith("Heavy noise") for w in noisy.warnings)
    img = edge_image((128, 128), 5.0, width_px=1.0, low=0.2, high=1.1, noise_std=0.01, rng=2)
    codes = np.clip(np.round(img * 255), 0, 255).astype(np.uint8)
    assert any(w.startswith("Clipping") for w in slanted_edge_mtf(codes).warnings)
    clean = slanted_edge_mtf(edge_image((128, 128), 5.0, width_px=1.0, low=0.2, high=0.8,
                                        noise_std=0.005, rng=3))
    assert clean.warnings == []


def test_uniform_image_raises():
    with pytest.raises(ValueError, match=r"slanted_edge_mtf\(\): image is constant"):
        slanted_edge_mtf(np.full((64, 64), 0.5))


def test_pure_noise_raises_no_edge():
    with pytest.raises(ValueError, match=r"slanted_edge_mtf\(\): no edge found"):
        slanted_edge_mtf(np.random.default_rng(0).normal(0.5, 0.01, (64, 64)))


# --- bad input --------------------------------------------------------------------------------

@pytest.mark.parametrize(
    "image, pitch, match",
    [
        (np.zeros((4, 64, 64)), 1.0, r"slanted_edge_mtf\(\): image must be a 2-D array \(H, W\); got shape \(4, 64, 64\)"),
        (np.zeros(64), 1.0, r"must be a 2-D array"),
        (np.zeros((15, 64)), 1.0, r"ROI of 15 x 64 px is too small; both sides must be at least 16 px"),
        (np.array([["a"] * 20] * 20), 1.0, r"image must be a numeric array"),
        (None, 0.0, r"pixel_pitch must be a positive finite number; got 0.0"),
        (None, -0.1, r"pixel_pitch must be a positive finite number; got -0.1"),
        (None, float("nan"), r"pixel_pitch must be a positive finite number; got nan"),
    ],
)
def test_bad_input_is_refused(image, pitch, match):
    if image is None:
        image = edge_image((32, 32), 5.0)
    with pytest.raises(ValueError, match=match):
        slanted_edge_mtf(image, pitch)


def test_nan_and_inf_are_refused():
    img = edge_image((32, 32), 5.0)
    img[3, 4] = np.nan
    img[5, 6] = np.inf
    with pytest.raises(ValueError, match=r"image contains 1 NaN and 1 Inf values; all pixels must be finite"):
        slanted_edge_mtf(img)


def test_bad_options_are_refused():
    img = edge_image((32, 32), 5.0)
    with pytest.raises(ValueError, match=r"unknown window 'kaiser'; allowed: auto, none, hann"):
        slanted_edge_mtf(img, window="kaiser")
    with pytest.raises(ValueError, match=r"oversampling must be an integer from 1 to 16; got 0"):
        slanted_edge_mtf(img, oversampling=0)
    with pytest.raises(ValueError, match=r"fit_order must be an integer from 1 to 5; got 7"):
        slanted_edge_mtf(img, fit_order=7)


def test_oversampling_and_frequency_range_options():
    img = edge_image((128, 128), 7.0, width_px=1.0)
    r8 = slanted_edge_mtf(img, oversampling=8, f_max_cy_px=1.5)
    assert r8.frequencies[-1] == pytest.approx(1.5, abs=1e-9)
    assert max_error_to_nyquist(r8.frequencies, r8.mtf, 7.0, 1.0) < 0.01
    half = slanted_edge_mtf(img, f_max_cy_px=0.5)
    assert half.frequencies[-1] == pytest.approx(0.5)
    with pytest.raises(ValueError, match=r"f_max_cy_px must be in \(0, 1\]; got 1.5"):
        slanted_edge_mtf(img, f_max_cy_px=1.5)
    # the classic Hann window is accepted (and is what biases public implementations)
    assert slanted_edge_mtf(img, window="hann").mtf50 > 0
