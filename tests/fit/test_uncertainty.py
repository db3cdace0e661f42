"""Curvature and profile intervals (``airr.fit.uncertainty``) on problems with a known answer."""
from __future__ import annotations

import math

import numpy as np
import pytest
import torch

from airr.fit.uncertainty import curvature, normal_quantile, profile_log_c


def _linear(jac: np.ndarray, x0: np.ndarray, noise: np.ndarray):
    """Whitened residuals of a linear model: r(x) = J (x - x0) + noise."""

    def r(x: np.ndarray) -> torch.Tensor:
        return torch.from_numpy(jac @ (np.asarray(x) - x0) + noise)

    return r


def test_curvature_of_a_linear_model_is_its_exact_covariance():
    rng = np.random.default_rng(0)
    jac = rng.standard_normal((50, 2)) * [3.0, 0.5]
    x0 = np.array([7.0, -1.0])
    noise = 0.5 * rng.standard_normal(50)  # chi^2/dof ~ 0.25: not scaled (scale = max(1, .))
    cur = curvature(_linear(jac, x0, noise), x0)
    assert cur.scale == 1.0 and cur.dof == 48
    np.testing.assert_allclose(cur.covariance, np.linalg.inv(jac.T @ jac), rtol=1e-9)
    np.testing.assert_allclose(cur.jacobian, jac, rtol=1e-9)


def test_curvature_scales_by_chi2_per_dof_above_one():
    rng = np.random.default_rng(1)
    jac = rng.standard_normal((40, 2))
    noise = 3.0 * rng.standard_normal(40)
    cur = curvature(_linear(jac, np.zeros(2), noise), np.zeros(2))
    assert cur.scale == pytest.approx(cur.chi2 / 38) and cur.scale > 4
    np.testing.assert_allclose(cur.covariance, cur.scale * np.linalg.inv(jac.T @ jac), rtol=1e-9)


def test_the_profile_of_a_quadratic_is_the_curvature_interval():
    """A linear model: the profile chi^2 is exactly quadratic, so both intervals agree."""
    rng = np.random.default_rng(2)
    jac = rng.standard_normal((60, 2)) * [2.0, 0.7]
    jac[:, 1] += 0.6 * jac[:, 0]  # correlated a and c, a valley
    x0 = np.array([math.log(1000.0), math.log(0.5)])
    r = _linear(jac, x0, np.zeros(60))
    cur = curvature(r, x0)
    prof = profile_log_c(r, cur, 0.9, (math.log(0.05), math.log(2.0)))
    z = normal_quantile(0.9)
    lo, hi = math.exp(x0[1] - z * cur.sigma[1]), math.exp(x0[1] + z * cur.sigma[1])
    assert prof.interval == pytest.approx((lo, hi), rel=1e-6)
    assert not prof.touches_bound and not prof.open_ended


def test_a_flat_side_reaches_the_bound_and_says_so():
    """c below 0.3 changes nothing (a curved valley that flattens): the interval touches the bound."""

    def r(x: np.ndarray) -> torch.Tensor:
        la, lc = float(x[0]), float(x[1])
        excess = max(lc - math.log(0.3), 0.0)
        return torch.tensor([10.0 * (la - 7.0), 3.0 * excess, 0.0], dtype=torch.float64)

    x = np.array([7.0, math.log(0.32)])
    cur = curvature(r, x)
    prof = profile_log_c(r, cur, 0.9, (math.log(0.05), math.log(2.0)))
    assert prof.touches_bound and prof.interval[0] == pytest.approx(0.05)
    assert prof.interval[1] > 0.32


def test_the_profile_finds_a_minimum_away_from_the_estimate():
    """An estimate off the chi^2's minimum (another loss's): the interval is the data's, around the minimum."""
    rng = np.random.default_rng(3)
    jac = rng.standard_normal((60, 2))
    x_min = np.array([7.0, math.log(0.5)])
    r = _linear(jac, x_min, np.zeros(60))
    x_hat = x_min + np.array([0.0, 0.15])  # 15 % off in c
    cur = curvature(r, x_hat)
    prof = profile_log_c(r, cur, 0.9, (math.log(0.05), math.log(2.0)))
    assert prof.interval[0] < 0.5 < prof.interval[1]
    assert prof.minimum < cur.chi2


def test_a_steep_side_is_refined_to_where_the_profile_crosses():
    """chi^2 = (exp(4 dlc) - 1)^2 in log c: the curvature's step overshoots far up the wall; the
    crossing is found by halving the bracket, not read off a straight line across it."""
    l0 = math.log(0.1)

    def r(x: np.ndarray) -> torch.Tensor:
        la, lc = float(x[0]), float(x[1])
        return torch.tensor([10.0 * (la - 7.0), math.exp(4.0 * (lc - l0)) - 1.0], dtype=torch.float64)

    cur = curvature(r, np.array([7.0, l0]))
    prof = profile_log_c(r, cur, 0.9, (math.log(0.05), math.log(2.0)))
    exact_hi = 0.1 * math.exp(math.log(1.0 + math.sqrt(prof.threshold)) / 4.0)
    assert prof.interval[1] == pytest.approx(exact_hi, rel=0.02)
    assert prof.touches_bound and prof.interval[0] == pytest.approx(0.05)
    no_refine = profile_log_c(r, cur, 0.9, (math.log(0.05), math.log(2.0)), max_refine=0)
    assert no_refine.interval[1] < 0.1 * math.exp(0.8 * (math.log(exact_hi) - l0))  # what it was: short
