"""A stage that stopped short says so: the Gauss-Newton step left at its estimate, in the
stage's own standard errors, and a note when it is larger than CONVERGED_SIGMA."""
from __future__ import annotations

import numpy as np
import pytest

from airr.fit import fit
from airr.fit.report import CONVERGED_SIGMA
from airr.fit.uncertainty import Curvature
from tests.fit.conftest import ANALYTIC_FIT, analytic_fit_data


def _fit(extra: list[str]):
    from airr.bench.fitting import fit_config

    return fit(analytic_fit_data(0.01, seed=2), fit_config([*ANALYTIC_FIT, "fit.crb=false", *extra]))


def test_a_converged_fit_leaves_no_step_and_one_stopped_short_is_flagged():
    done = _fit([])
    s1 = done.uncertainty["stage1"]
    assert s1["converged"] and max(abs(z) for z in s1["gauss_newton_step_sigma"]) < 0.2
    assert not any("did not converge" in n for n in done.notes)
    # one step from far away, no correction rounds: the optimiser stops where it is
    short = _fit(["stages.joint.iterations=1", "render.correction_rounds=0", "retroreflector.a=700",
                  "retroreflector.c_mm=1.0"])
    s1 = short.uncertainty["stage1"]
    assert not s1["converged"] and max(abs(z) for z in s1["gauss_newton_step_sigma"]) > CONVERGED_SIGMA
    assert any(n.startswith("stage 1 did not converge") and "stages.joint.iterations" in n for n in short.notes)


def test_the_step_is_the_linear_least_squares_answer():
    """On residuals linear in x the step from any x lands on the least-squares solution."""
    rng = np.random.default_rng(0)
    j = rng.normal(size=(30, 2))
    truth = np.array([0.3, -0.2])
    y = j @ truth + 0.01 * rng.normal(size=30)
    x = np.array([1.0, 1.0])
    r = j @ x - y
    cov = np.linalg.inv(j.T @ j)
    cur = Curvature(x=x, jacobian=j, chi2=float(r @ r), dof=28, scale=1.0, covariance=cov, residuals=r)
    solution = np.linalg.lstsq(j, y, rcond=None)[0]
    assert cur.step_in_sigma() * cur.sigma == pytest.approx(solution - x, rel=1e-9)


def test_a_parameter_on_its_bound_is_held_in_the_step():
    """Where the chi^2 falls beyond c's bound, the free step would carry a along a move the
    bound forbids: with c held, a's step is the one at fixed c (here 0: a is at its best)."""
    jac = np.array([[1.0, 1.0], [1.0, 0.0], [0.0, 1.0]])
    r = np.array([1.0, -1.0, 2.0])  # J_a^T r = 0: a is optimal for the c it has
    cur = Curvature(x=np.zeros(2), jacobian=jac, chi2=float(r @ r), dof=1, scale=1.0,
                    covariance=np.linalg.inv(jac.T @ jac), residuals=r)
    free = cur.step_in_sigma()
    assert free[0] == pytest.approx(1.0 / np.sqrt(2.0 / 3.0)) and free[1] == pytest.approx(-2.0 / np.sqrt(2.0 / 3.0))
    assert np.allclose(cur.step_in_sigma(held=(1,)), [0.0, 0.0])
    r2 = r + np.array([0.5, 0.5, 0.0])  # now a is off its best by -J_a^T r / |J_a|^2 = -0.5
    held = Curvature(x=np.zeros(2), jacobian=jac, chi2=float(r2 @ r2), dof=1, scale=1.0,
                     covariance=np.linalg.inv(jac.T @ jac), residuals=r2).step_in_sigma(held=(1,))
    assert held[0] == pytest.approx(-0.5 / np.sqrt(0.5)) and held[1] == 0.0
