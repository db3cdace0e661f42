"""airr.mtf.mtf_difference: known answers, mismatched grids, every accepted form, bad input."""
from __future__ import annotations

import math

import numpy as np
import pytest
import torch

from airr.mtf import MTFResult, mtf_difference, slanted_edge_mtf, surrogate_mtf
from tests.mtf._helpers import edge_image


def _line(f, slope):
    return 1.0 - slope * np.asarray(f)


def test_known_answers_on_one_grid():
    f = np.linspace(0.0, 2.0, 41)
    ref = (f, _line(f, 0.3))
    cur = (f, _line(f, 0.4))  # differs by 0.1 f: largest at f_max, zero at 0
    assert mtf_difference(cur, ref, f_max=1.0) == pytest.approx(0.1, abs=1e-12)
    # rms of 0.1 f over [0, 1]: 0.1 / sqrt(3); the trapezoid of f² on 21 points is off by 1/(6·20²)
    assert mtf_difference(cur, ref, f_max=1.0, metric="rms") == pytest.approx(0.1 * math.sqrt(1 / 3 + 1 / 2400), rel=1e-9)
    assert mtf_difference(ref, ref) == 0.0


def test_band_end_between_grid_points_is_interpolated():
    f = np.linspace(0.0, 2.0, 9)  # step 0.25: 0.9 is not a grid point
    ref, cur = (f, _line(f, 0.3)), (f, _line(f, 0.4))
    assert mtf_difference(cur, ref, f_max=0.9) == pytest.approx(0.09, abs=1e-12)
    # grid points beyond f_max do not count (only through the interpolation at f_max)
    bumped = (f, np.where(f > 1.0, 5.0, _line(f, 0.3)))
    assert mtf_difference(bumped, ref, f_max=1.0) == 0.0
    # at 1.1: 0.4 of the way from 0.7 (f = 1) to 5.0 (f = 1.25), against 1 - 0.33
    assert mtf_difference(bumped, ref, f_max=1.1) == pytest.approx(0.7 + 0.4 * 4.3 - 0.67, rel=1e-9)


def test_mismatched_grids_use_the_reference_grid():
    fine = np.linspace(0.0, 1.5, 301)
    coarse = np.linspace(0.0, 1.2, 7)
    curve = (fine, np.cos(fine))
    ref = (coarse, np.cos(coarse))
    # a smooth curve on a fine grid, interpolated at the coarse points: within interpolation error
    assert mtf_difference(curve, ref, f_max=1.0) < 1e-5
    # the other way round the coarse curve is interpolated: its chord error shows (~ h² / 8)
    assert 1e-3 < mtf_difference(ref, curve, f_max=1.0) < 0.2 ** 2 / 8 + 1e-6


def test_accepts_results_tensors_and_pairs():
    img = edge_image((64, 64), 5.0, width_px=1.5, low=0.1, high=0.9, noise_std=0.0, rng=0)
    exact = slanted_edge_mtf(img, 0.1)
    sur = surrogate_mtf(torch.as_tensor(img), 0.1)
    assert isinstance(exact, MTFResult)
    d = mtf_difference(sur, exact, f_max=2.0)
    assert d < 1e-6  # the surrogate reproduces the exact estimator (tests/mtf/test_surrogate.py)
    pair = (torch.as_tensor(exact.frequencies), torch.tensor(exact.mtf, requires_grad=True))
    assert mtf_difference(pair, exact, f_max=2.0) == 0.0
    assert mtf_difference([list(exact.frequencies), list(exact.mtf)], exact, f_max=2.0) == 0.0


@pytest.mark.parametrize(
    "kwargs, message",
    [
        (dict(metric="mean"), r"metric='mean' is unknown; allowed: max, rms"),
        (dict(f_max=0.0), r"f_max must be a positive finite number; got 0.0"),
        (dict(f_max=float("nan")), r"f_max must be a positive finite number"),
        (dict(f_max="x"), r"f_max must be a positive number; got 'x'"),
        (dict(f_max=3.0), r"f_max=3.0 lies beyond the curve's frequency range \(it ends at 2\)"),
    ],
)
def test_bad_arguments(kwargs, message):
    f = np.linspace(0.0, 2.0, 5)
    with pytest.raises(ValueError, match=r"airr.mtf.mtf_difference\(\): " + message):
        mtf_difference((f, 1 - 0.1 * f), (f, 1 - 0.2 * f), **kwargs)


def test_bad_curves():
    f = np.linspace(0.0, 2.0, 5)
    good = (f, 1 - 0.1 * f)
    api = r"airr.mtf.mtf_difference\(\): "
    with pytest.raises(TypeError, match=api + "curve must be an MTFResult, a SurrogateMTF or a pair"):
        mtf_difference(np.ones(5), good)
    with pytest.raises(ValueError, match=api + r"reference must have 1-D frequencies .* got \(5,\) and \(2, 5\)"):
        mtf_difference(good, (f, np.ones((2, 5))))
    with pytest.raises(ValueError, match=api + "curve has NaN or Inf"):
        mtf_difference((f, np.full(5, np.nan)), good)
    with pytest.raises(ValueError, match=api + "reference's frequencies must be strictly increasing"):
        mtf_difference(good, (f[::-1], 1 - 0.1 * f))
    with pytest.raises(ValueError, match=api + "the reference starts at f = 0.5"):
        mtf_difference(good, (f + 0.5, 1 - 0.1 * f))
    with pytest.raises(ValueError, match=api + "f_max=1.0 lies beyond the reference's frequency range"):
        mtf_difference(good, (f / 4, 1 - 0.1 * f))
    with pytest.raises(ValueError, match=api + "curve has 1 frequency"):
        mtf_difference((f[:1], f[:1]), good)
