"""The MTF on a frequency grid (mtf_on_grid) and the mean MTF with its band rule (airr.mtf.band)."""
from __future__ import annotations

import numpy as np
import pytest
import torch

from airr.model import measure_mtf
from airr.mtf import (
    MTF_METHODS,
    MTFOnGrid,
    band_frequencies,
    band_mask,
    mean_mtf,
    mtf_on_grid,
    slanted_edge_mtf,
    surrogate_mtf,
)
from tests.mtf._helpers import edge_image, edge_mtf_truth

PITCH_MM = 0.1  # 1 cycle/px = 10 lp/mm, Nyquist 5 lp/mm
GRID_MM = np.linspace(0.0, 5.0, 41)  # lp/mm, up to Nyquist, not on the estimator's 1/256 cycle/px grid


@pytest.fixture(scope="module")
def edge() -> np.ndarray:
    return edge_image((128, 128), 5.0, width_px=1.0)


# --- mtf_on_grid: known answers ---------------------------------------------------------------

@pytest.mark.parametrize("method", MTF_METHODS)
def test_the_mtf_on_a_grid_matches_the_analytic_truth(edge, method):
    r = mtf_on_grid(edge, PITCH_MM, GRID_MM, method=method)
    assert isinstance(r, MTFOnGrid) and r.method == method
    m = r.mtf if method == "exact" else r.mtf.detach().numpy()
    f = r.frequencies if method == "exact" else r.frequencies.numpy()
    np.testing.assert_array_equal(f, GRID_MM)
    truth = edge_mtf_truth(GRID_MM * PITCH_MM, 5.0, width_px=1.0)
    # the estimators' own target on noise-free edges: 0.01 worst error up to Nyquist (the
    # exact one adds the linear interpolation between its 1/256 cycle/px points, ~1e-5 here)
    assert np.abs(m - truth).max() < 0.01


def test_exact_is_the_estimators_curve_interpolated_and_its_own_grid_without_frequencies(edge):
    res = slanted_edge_mtf(edge, PITCH_MM)
    native = mtf_on_grid(edge, PITCH_MM)
    np.testing.assert_array_equal(native.frequencies, res.frequencies)
    np.testing.assert_array_equal(native.mtf, res.mtf)
    on = mtf_on_grid(edge, PITCH_MM, torch.as_tensor(GRID_MM))  # a tensor grid is taken as NumPy
    np.testing.assert_array_equal(on.mtf, np.interp(GRID_MM, res.frequencies, res.mtf))
    np.testing.assert_array_equal(on.mtf, native.at(GRID_MM))
    assert on.estimate.mtf50 == res.mtf50 and on.geometry is on.estimate.geometry


def test_surrogate_is_evaluated_at_the_grid_and_keeps_the_graph(edge):
    res = slanted_edge_mtf(edge, PITCH_MM)
    x = torch.as_tensor(edge).requires_grad_(True)
    r = mtf_on_grid(x, PITCH_MM, torch.as_tensor(GRID_MM), method="surrogate", geometry=res.geometry)
    ref = surrogate_mtf(x.detach(), PITCH_MM, frequencies=torch.as_tensor(GRID_MM), geometry=res.geometry)
    assert torch.equal(r.mtf.detach(), ref.mtf)
    assert r.mtf.dtype == torch.float64 and r.mtf.requires_grad
    r.mean_mtf(1.0).backward()
    assert x.grad is not None and float(x.grad.abs().sum()) > 0


def test_the_model_selection_measures_through_mtf_on_grid(edge):
    for method in MTF_METHODS:
        f, m = measure_mtf(torch.as_tensor(edge), PITCH_MM, method)
        r = mtf_on_grid(edge, PITCH_MM, method=method)
        np.testing.assert_array_equal(f, np.asarray(r.frequencies))
        np.testing.assert_array_equal(m, np.asarray(r.mtf.detach() if method == "surrogate" else r.mtf))


# --- mean_mtf and the band --------------------------------------------------------------------

def test_band_rule_known_answers():
    f = np.array([0.0, 0.25, 0.5, 0.75, 1.0])
    np.testing.assert_array_equal(band_frequencies(f, 0.6), [0.0, 0.25, 0.5, 0.6])
    np.testing.assert_array_equal(band_frequencies(f, 0.5), [0.0, 0.25, 0.5])  # a grid point is not repeated
    np.testing.assert_array_equal(band_mask(f, 0.5), [False, True, True, False, False])
    assert torch.equal(band_mask(torch.as_tensor(f), 0.5), torch.tensor([False, True, True, False, False]))


@pytest.mark.parametrize("f_max, expected", [(1.0, 0.75), (0.55, 1.0 - 0.25 * 0.55), (None, 0.75)])
def test_mean_mtf_of_a_line_is_exact(f_max, expected):
    # trapezoid is exact for a line: mean of 1 - f/2 over [0, F] = 1 - F/4
    f = np.linspace(0.0, 1.0, 11)
    for mtf in (1.0 - 0.5 * f, torch.as_tensor(1.0 - 0.5 * f)):
        assert float(mean_mtf(f, mtf, f_max)) == pytest.approx(expected, abs=1e-14)


def test_mean_mtf_of_the_exact_curve_is_the_analytic_mean():
    r = mtf_on_grid(edge_image((128, 128), 5.0, width_px=2.0), PITCH_MM)
    f = np.linspace(0, 0.1, 2001)
    t = edge_mtf_truth(f, 5.0, width_px=2.0)
    truth = float(np.sum(0.5 * (t[1:] + t[:-1]) * np.diff(f))) / 0.1
    assert r.mean_mtf(1.0) == pytest.approx(truth, abs=2e-3)  # as the exact estimator's own test
    assert r.mean_mtf(1.0) == r.estimate.mean_mtf(1.0) == mean_mtf(r.frequencies, r.mtf, 1.0)


@pytest.mark.parametrize("f_max", [0.37, 0.5, 1.0, None])
def test_numpy_and_torch_agree(f_max):
    rng = np.random.default_rng(0)
    f = np.concatenate([[0.0], np.cumsum(rng.uniform(0.01, 0.1, 19))])
    f = f / f[-1]
    m = rng.uniform(0.0, 1.0, (3, f.size))
    t = mean_mtf(torch.as_tensor(f), torch.as_tensor(m), f_max)
    assert t.shape == (3,)
    for i in range(3):  # the same rule; only the summation order differs
        assert float(t[i]) == pytest.approx(mean_mtf(f, m[i], f_max), abs=1e-14)


def test_the_result_classes_and_the_fits_rule_are_the_function():
    img = edge_image((64, 64), 5.0, width_px=1.5, noise_std=0.01, rng=3)
    s = surrogate_mtf(torch.as_tensor(img), PITCH_MM)
    for f_max in (0.7, 1.0, float(s.frequencies[10])):
        assert torch.equal(s.mean_mtf(f_max), mean_mtf(s.frequencies, s.mtf, f_max))
    # f_max=None is the fit's rule (the whole grid over its span), bit for bit
    for dtype in (torch.float32, torch.float64):
        f = torch.linspace(0.0, 1.0, 21, dtype=dtype)
        m = torch.rand(4, 21, dtype=dtype, generator=torch.Generator().manual_seed(1))
        assert torch.equal(mean_mtf(f, m), torch.trapezoid(m, f, dim=-1) / (f[-1] - f[0]))
    # ... which differs from f_max=f[-1] only on a grid that starts above 0
    f = np.linspace(0.5, 1.0, 6)
    assert mean_mtf(f, np.ones(6)) == 1.0 and mean_mtf(f, np.ones(6), 1.0) == 0.5


def test_mean_mtf_gradient():
    f = torch.linspace(0.0, 1.0, 9, dtype=torch.float64)
    m = torch.rand(9, dtype=torch.float64, generator=torch.Generator().manual_seed(2)).requires_grad_(True)
    assert torch.autograd.gradcheck(lambda x: mean_mtf(f, x, 0.61), (m,))


# --- bad input ---------------------------------------------------------------------------------

def test_bad_input_messages(edge):
    with pytest.raises(ValueError, match=r"^airr\.mtf\.mtf_on_grid\(\): method='fast' is unknown; allowed: exact, surrogate"):
        mtf_on_grid(edge, PITCH_MM, method="fast")
    with pytest.raises(ValueError, match=r"^airr\.mtf\.mtf_on_grid\(\): frequencies must be finite and in \[0, 10\] .*; got 12\.0"):
        mtf_on_grid(edge, PITCH_MM, [1.0, 12.0])
    with pytest.raises(ValueError, match=r"^airr\.mtf\.mtf_on_grid\(\): frequencies must be .*; got -1\.0"):
        mtf_on_grid(edge, PITCH_MM, [-1.0, 1.0])
    with pytest.raises(ValueError, match=r"^airr\.mtf\.mtf_on_grid\(\): geometry=EdgeGeometry is only used by method='surrogate'"):
        mtf_on_grid(edge, PITCH_MM, geometry=slanted_edge_mtf(edge).geometry)
    with pytest.raises(ValueError, match=r"^airr\.model\.measure_mtf\(\): method='fast' is unknown"):
        measure_mtf(edge, PITCH_MM, "fast")
    with pytest.raises(ValueError, match=r"^MTFOnGrid\.at\(\): frequencies must be .*; got 11\.0"):
        mtf_on_grid(edge, PITCH_MM).at([11.0])
    with pytest.raises(ValueError, match=r"^MTFOnGrid\.at\(\): frequencies must be finite and in \[1, 5\] .*; got 0\.5"):
        mtf_on_grid(edge, PITCH_MM, [1.0, 5.0]).at([0.5, 2.0])
    f = np.linspace(0.0, 1.0, 5)
    for mtf in (np.ones(5), torch.ones(5)):
        with pytest.raises(ValueError, match=r"^airr\.mtf\.mean_mtf\(\): f_max must be in \(0, 1\] .*; got 20"):
            mean_mtf(f, mtf, 20)
        with pytest.raises(ValueError, match=r"^airr\.mtf\.mean_mtf\(\): f_max must be .*; got nan"):
            mean_mtf(f, mtf, float("nan"))
        with pytest.raises(ValueError, match=r"^airr\.mtf\.mean_mtf\(\): frequencies must be finite and strictly increasing"):
            mean_mtf(f[::-1].copy(), mtf)
    with pytest.raises(ValueError, match=r"^airr\.mtf\.mean_mtf\(\): mtf must have the frequencies' shape \(5,\); got \(4,\)"):
        mean_mtf(f, np.ones(4))
    with pytest.raises(ValueError, match=r"^airr\.mtf\.mean_mtf\(\): mtf must end in the frequencies' length 5; got shape \(2, 4\)"):
        mean_mtf(f, torch.ones(2, 4))
    with pytest.raises(ValueError, match=r"^SurrogateMTF\.mean_mtf\(\): f_max must be in \(0, 10\] .*; got 20"):
        surrogate_mtf(torch.as_tensor(edge), PITCH_MM).mean_mtf(20)
