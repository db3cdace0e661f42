"""The derivative-free searches of mtf=exact on known minima."""
from __future__ import annotations

import numpy as np
import pytest

from airr.fit.config import SearchConfig
from airr.fit.search import bounded_scalar, nelder_mead


def test_nelder_mead_finds_an_ill_conditioned_minimum_within_bounds():
    target = np.array([0.3, -0.2])

    def f(x):
        d = x - target
        return float(d[0] ** 2 + 30 * (d[0] - d[1]) ** 2)  # a long valley, like (log a, log c)

    x, fx = nelder_mead(f, np.zeros(2), (np.array([-1.0, -1.0]), np.array([1.0, 1.0])), SearchConfig(max_evals=200, xatol=1e-5, fatol=1e-12))
    assert np.allclose(x, target, atol=1e-3) and fx < 1e-6


def test_nelder_mead_respects_bounds():
    x, _ = nelder_mead(lambda x: float(((x - 5.0) ** 2).sum()), np.zeros(2), (np.array([-1.0, -1.0]), np.array([1.0, 1.0])), SearchConfig())
    assert np.all(x <= 1.0 + 1e-12)


def test_bounded_scalar_brent():
    x = bounded_scalar(lambda t: (t - 0.1) ** 2, 0.0, (-5.0, 5.0), SearchConfig(xatol=1e-6))
    assert x == pytest.approx(0.1, abs=1e-5)
    # the bracket is x0 +- 0.3 clipped to the bounds
    x = bounded_scalar(lambda t: (t - 0.1) ** 2, 0.0, (-5.0, 0.05), SearchConfig(xatol=1e-6))
    assert x == pytest.approx(0.05, abs=1e-4)
