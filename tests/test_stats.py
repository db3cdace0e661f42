"""airr._stats: the standard error of a mean (known answers, the axis form, too few samples)."""
from __future__ import annotations

import math

import numpy as np

from airr._stats import standard_error


def test_standard_error_known_answer():
    # samples 1, 2, 3, 4: sample std (ddof 1) sqrt(5/3), over sqrt(4)
    assert standard_error([1.0, 2.0, 3.0, 4.0]) == math.sqrt(5.0 / 3.0) / 2.0
    assert isinstance(standard_error(np.array([0.5, 1.5])), float)


def test_standard_error_along_an_axis_matches_each_column():
    x = np.random.default_rng(0).normal(size=(6, 3))
    se = standard_error(x, axis=0)
    assert se.shape == (3,)
    for j in range(3):
        assert se[j] == standard_error(x[:, j])


def test_fewer_than_two_samples_have_no_spread_nan_not_zero():
    assert math.isnan(standard_error([]))
    assert math.isnan(standard_error([2.0]))
    se = standard_error(np.ones((1, 4)), axis=0)
    assert se.shape == (4,) and np.isnan(se).all()
