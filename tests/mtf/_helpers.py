"""Helpers of the MTF tests: analytic edges and their truth (one place)."""
from __future__ import annotations

import numpy as np
import pytest

from airr.mtf import mtf_difference
from airr.mtf.synthetic import edge_image, edge_mtf_crossing, edge_mtf_truth


def truth_mtf50(angle_deg: float, width_px: float, psf: str = "gaussian", level: float = 0.5) -> float:
    """Frequency (cycles/px) where the analytic MTF falls to ``level``."""
    return edge_mtf_crossing(angle_deg, width_px=width_px, psf=psf, level=level)


def max_error_to_nyquist(freq_px: np.ndarray, mtf: np.ndarray, angle_deg: float, width_px: float,
                         psf: str = "gaussian") -> float:
    truth = edge_mtf_truth(freq_px, angle_deg, width_px=width_px, psf=psf)
    return mtf_difference((freq_px, mtf), (freq_px, truth), f_max=0.5)


def assert_same_geometry(a, b, coef_px: float, window_px: float = 1e-4) -> None:
    """Two fits of one ROI agree: the same sampling, the edge within ``coef_px``, the window within ``window_px``.

    (The window centre is an LSF centroid over a range set by the LSF's peak bin. Where two bins
    tie to rounding it moves: by 3e-5 px for the exponential edge of the tests, by 0.011 px for a
    noise-free sinc^2 edge whose symmetric LSF peaks between two bins; the MTF does not move,
    the window being flat over the LSF. The edges checked with this helper have no such tie.)
    """
    assert (a.shape, a.transposed, a.polarity, a.oversampling, a.n_bins) == (
        b.shape, b.transposed, b.polarity, b.oversampling, b.n_bins)
    assert a.bin_origin_px == pytest.approx(b.bin_origin_px, abs=1e-12)
    np.testing.assert_allclose(a.coefficients, b.coefficients, rtol=0, atol=coef_px)
    assert a.window_center_px == pytest.approx(b.window_center_px, abs=window_px)
    np.testing.assert_allclose(a.window_flat_px, b.window_flat_px, rtol=0, atol=2 * window_px)
    np.testing.assert_allclose(a.window_taper_px, b.window_taper_px, rtol=0, atol=2 * window_px)
    assert a.noise_std == pytest.approx(b.noise_std, rel=1e-6, abs=1e-12)


__all__ = ["assert_same_geometry", "edge_image", "edge_mtf_truth", "truth_mtf50", "max_error_to_nyquist"]
