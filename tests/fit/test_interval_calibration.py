"""The stage-1 intervals hold the truth as often as they say: a linear-Gaussian problem with a
known answer run through the report's own interval code (airr.fit.report.joint_intervals).

In (log a, log c_mm) the residuals are r(x) = J x - y with y = J x* + e, e ~ N(0, I) (already
whitened), and J has the a-c valley of stage 1 (a correlation of about +0.9). Over many draws the
90 % intervals of a and c_mm must hold x* in 90 % of them; intervals half as wide hold it in
about 59 %, twice as wide in about 99.9 %, so either fails.
"""
from __future__ import annotations

import math

import numpy as np
import torch

from airr.fit.report import joint_intervals

DRAWS = 300
LEVEL = 0.9


def _problem(rng: np.random.Generator):
    f = np.linspace(0.05, 1.0, 40)
    jac = np.stack([80.0 * f * np.exp(-1.5 * f), -40.0 * f**2 * np.exp(-f)], axis=1)
    x_true = np.array([math.log(1250.0), math.log(0.7)])
    y = jac @ x_true + rng.standard_normal(f.size)
    x_hat = np.linalg.lstsq(jac, y, rcond=None)[0]
    return jac, y, x_true, x_hat


def test_stage1_intervals_hold_the_truth_at_their_level():
    rng = np.random.default_rng(2024)
    held = {"a": 0, "c": 0}
    corr = []
    for _ in range(DRAWS):
        jac, y, x_true, x_hat = _problem(rng)
        jt, yt = torch.from_numpy(jac), torch.from_numpy(y)

        def residuals(x: np.ndarray) -> torch.Tensor:
            return jt @ torch.as_tensor(np.asarray(x, dtype=np.float64)) - yt

        iv = joint_intervals(residuals, math.exp(x_hat[0]), math.exp(x_hat[1]), LEVEL, (0.01, 5.0))
        a_true, c_true = math.exp(x_true[0]), math.exp(x_true[1])
        held["a"] += iv.a_interval[0] <= a_true <= iv.a_interval[1]
        held["c"] += iv.c_interval[0] <= c_true <= iv.c_interval[1]
        cov = iv.curvature.covariance
        corr.append(cov[0, 1] / math.sqrt(cov[0, 0] * cov[1, 1]))
    assert np.mean(corr) > 0.6  # the valley of stage 1: a sharper lobe trades against a larger shift
    se = math.sqrt(LEVEL * (1 - LEVEL) / DRAWS)  # 0.017
    for name, n in held.items():
        assert abs(n / DRAWS - LEVEL) < 3.5 * se, f"{name}: {n} of {DRAWS} intervals held the truth"
