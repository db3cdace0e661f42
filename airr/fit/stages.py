"""The paper's three estimation stages (section 3.2) on a :class:`airr.fit.fitproblem.FitProblem`.

1. :func:`fit_joint`: ``a`` and ``c_mm`` jointly at 0 degrees over all floating distances.
2. :func:`fit_angle`: ``a`` per observation angle at the shortest distance, ``c_mm`` fixed. At
   0 degrees stage 1's ``a`` stands (it was fitted there).
3. :func:`fit_reflectance`: ``mu`` per observation angle from the luminance ratio (Eq. 8).

Stages 1 and 2 minimise one of two losses (``fit.loss``):

* ``paper``: Eq. 6 (MTF curve MSE) at the shortest distance + ``slope_weight`` x Eq. 7 (slope
  of mean MTF against distance) in stage 1, Eq. 6 in stage 2, as in the paper;
* ``likelihood``: the chi^2 of the MTF curves at every 0-degree capture (stage 1) or at the
  angle's capture (stage 2), each residual whitened by its covariance from the capture's own
  noise and the renders' Monte Carlo noise (:mod:`airr.fit.likelihood`).

``mtf.kind='surrogate'`` (default): gradients flow render -> surrogate MTF -> loss, and the
optimiser (:mod:`airr.fit.optimiser`) steps ``log a`` / ``log c_mm`` (positivity and relative
steps; bounds by projection). ``mtf.kind='exact'``: the exact ISO estimator stays outside the
graph, as in the paper, and a derivative-free search minimises. Stage 3 is the same in both:
the ratio is linear in mu, so Gauss-Newton steps through the render's gradient of Eq. 8
converge in two or three renders.

Each stage takes its typed settings (:mod:`airr.fit.config` dataclasses) and a
:class:`airr.fit.optimiser.SolverSettings`; none reads a whole config.
"""
from __future__ import annotations

import logging
import math
import time
from dataclasses import asdict, dataclass, field
from typing import Any, Callable

import numpy as np
import torch

from airr.fit.config import AngleStageConfig, JointStageConfig, ReflectanceStageConfig
from airr.fit.data import FitDataError
from airr.fit.fitproblem import FitProblem
from airr.fit.geometry import refresh_render_geometry
from airr.fit.likelihood import (
    angle_residuals_weighted,
    camera_blur_at,
    joint_residuals_weighted,
    refresh_whiteners,
    update_weights,
)
from airr.fit.losses import luminance_ratio, mean_mtf, mtf_curve_loss, reflectance_loss, slope_residual
from airr.fit.noise import ratio_stderr
from airr.fit.optimiser import Progress, ResidualFn, SolverSettings, bounds_log, minimise
from airr.fit.points import Point, point
from airr.fit.rendering import Scalar, adds_surface_ghost, render, rendered_curve, update_corrections
from airr.fit.state import StateRecord
from airr.render.api import render_source
from airr.render.stray import surface_ghost_ratio

__all__ = [
    "RENDER_MU_RANGE",
    "estimate_render_mu",
    "LOSSES",
    "StageResult",
    "angle_loss",
    "angle_residuals",
    "fit_angle",
    "fit_joint",
    "fit_reflectance",
    "fix_oblique_camera_blur",
    "joint_loss",
    "joint_residuals",
    "rendered_ratio",
    "source_view",
]

log = logging.getLogger("airr.fit")

#: The losses of stages 1 and 2 (``fit.loss``).
LOSSES = ("paper", "likelihood")


# ---------------------------------------------------------------------------------------------
# Stage results
# ---------------------------------------------------------------------------------------------


@dataclass
class StageResult:
    """What one stage (or one angle of a stage) found.

    Attributes:
        params: fitted values (``a``, ``c_mm``, ``mu`` as the stage fits them).
        loss: final loss; ``components``: its terms (``eq6``, ``eq7``, ``eq8``, ``chi2``).
        history: loss per iteration or evaluation.
        evaluations: renders-with-loss evaluated; ``seconds``: wall time of the stage.
        method: how it was minimised (``gradient``, ``search``, ``gauss-newton``, ``stage 1``).
        state: the corrections and render variances it left (:func:`save_state`).
    """

    params: dict[str, float]
    loss: float
    components: dict[str, float] = field(default_factory=dict)
    history: list[float] = field(default_factory=list)
    evaluations: int = 0
    seconds: float = 0.0
    method: str = ""
    #: the problem's per-capture state the stage left (control-variate corrections, render
    #: variances; ``"angle|distance"`` -> list), so a resumed run continues from the same state
    state: StateRecord = field(default_factory=dict)

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> "StageResult":
        return cls(**d)


def save_state(problem: FitProblem, points: list[Point]) -> StateRecord:
    """The state a stage leaves at ``points`` as JSON-ready lists (:meth:`airr.fit.state.FitState.record`)."""
    return problem.state.record(points)


def restore_state(problem: FitProblem, state: StateRecord | None) -> None:
    """Puts :func:`save_state`'s corrections, render variances (and their whiteners) and render
    geometries back."""
    geometry_at, weighted = problem.state.load(state)
    for p, at in geometry_at.items():  # the same render, so the same geometry, again
        have = problem.state.render_geometry.get(p)
        if have is None or at != have.at:
            refresh_render_geometry(problem, [p], at[0], at[1])
    refresh_whiteners(problem, weighted)


def check_loss(loss: str) -> str:
    """``loss`` if it is one of :data:`LOSSES`, else a FitDataError naming it."""
    if loss not in LOSSES:
        raise FitDataError(f"airr-fit: fit.loss={loss!r} is unknown; allowed: {', '.join(map(repr, LOSSES))}.")
    return loss


def _rounds(
    problem: FitProblem,
    solver: SolverSettings,
    loss_fn: ResidualFn,
    x0: np.ndarray,
    lo: np.ndarray,
    hi: np.ndarray,
    iterations: int,
    lr: float | None,
    points: list[Point],
    to_params: Callable[[np.ndarray], tuple[float, float]],
    progress: Progress | None,
    weight_seeds: int | None = None,
) -> tuple[np.ndarray, list[float]]:
    """A first round, then up to ``solver.correction_rounds`` rounds each after a new
    correction, until a round moves the estimate by at most ``solver.correction_tol`` (in
    every log-parameter) from where its correction was made.

    The control-variate correction and the weights are made at one estimate and hold near
    it only: a fit that ends far from where they were made minimises another loss than the
    chi^2 at its own estimate (from a distant start, a fixed two rounds left the estimates
    outside their intervals: docs/fitting.md, "Rounds until the correction holds"). So the
    rounds go on until the estimate and its correction agree.

    ``weight_seeds``: with the likelihood loss, the weights of ``points`` are measured at the
    start and after every correction (renders at that many extra seeds); None: no weights.
    """
    history: list[float] = []
    if weight_seeds is not None:
        update_weights(problem, points, *to_params(x0), weight_seeds)
    x = minimise(solver, loss_fn, x0, lo, hi, iterations, lr, history, progress)
    # The rounds also restart the optimiser (a new metric at the estimate), so they run for
    # captures without Monte Carlo noise too (the analytic model: no correction to make).
    extra = int(solver.correction_rounds) if problem.reference_spp > 0 else 0
    for k in range(extra):
        made_at = np.array(x, dtype=float, copy=True)
        refresh_render_geometry(problem, points, *to_params(x))
        update_corrections(problem, points, *to_params(x))
        if weight_seeds is not None:
            update_weights(problem, points, *to_params(x), weight_seeds)
        x = minimise(solver, loss_fn, x, lo, hi, iterations, lr, history, progress)
        moved = float(np.max(np.abs(np.asarray(x, dtype=float) - made_at)))
        log.debug("correction round %d: the estimate moved %.3g in log-parameters", k + 1, moved)
        if moved <= solver.correction_tol:
            break
    return x, history


# ---------------------------------------------------------------------------------------------
# Stage 1
# ---------------------------------------------------------------------------------------------


def joint_residuals(
    problem: FitProblem, a: Scalar, c_mm: Scalar, slope_weight: float, all_distances: bool = False
) -> torch.Tensor:
    """Residuals whose squares sum to Eq. 6 (shortest distance) + ``slope_weight`` x Eq. 7.

    With ``all_distances``, Eq. 6 is the mean over every floating distance instead (an
    option beyond the paper: more data for the weakly identified c_mm).

    Returns:
        ``(K + 1,)`` (or ``(N K + 1,)``): ``(y_i - t_i) / sqrt(K)`` for the K frequencies
        above 0, then ``sqrt(slope_weight) (d_cg - d_real)`` (slopes per 100 mm).
    """
    curves = [rendered_curve(problem, 0.0, d, a, c_mm) for d in problem.distances_mm]
    target0 = torch.from_numpy(problem.target(0.0, problem.shortest_mm).mtf)
    k = target0.numel() - 1
    if all_distances:
        n = len(curves)
        r6 = torch.cat(
            [(cu[1:] - torch.from_numpy(problem.target(0.0, d).mtf)[1:]) / math.sqrt(k * n)
             for cu, d in zip(curves, problem.distances_mm)]
        )
    else:
        r6 = (curves[0][1:] - target0[1:]) / math.sqrt(k)
    means = torch.stack([mean_mtf(problem.frequencies, cu) for cu in curves])
    dist = torch.tensor(problem.distances_mm, dtype=torch.float64)
    r7 = math.sqrt(slope_weight) * slope_residual(dist, means, problem.measured_means())
    return torch.cat([r6, r7.reshape(1)])


def joint_loss(
    problem: FitProblem, a: Scalar, c_mm: Scalar, slope_weight: float, all_distances: bool = False
) -> tuple[torch.Tensor, dict[str, float]]:
    """Eq. 6 at the shortest distance + ``slope_weight`` x Eq. 7 over all distances (0 deg)."""
    r = joint_residuals(problem, a, c_mm, slope_weight, all_distances)
    eq6 = (r[:-1] ** 2).sum()
    eq7 = r[-1] ** 2 / slope_weight if slope_weight > 0 else r[-1] * 0
    return eq6 + slope_weight * eq7, {"eq6": float(eq6), "eq7": float(eq7)}


def fit_joint(
    problem: FitProblem,
    stage: JointStageConfig,
    solver: SolverSettings,
    a0: float,
    c0: float,
    *,
    loss: str = "paper",
    weight_seeds: int = 2,
    progress: Progress | None = None,
) -> StageResult:
    """Stage 1: (a, c_mm) at 0 degrees (module docstring).

    Args:
        problem: the fit's problem (its corrections and weights are updated in place).
        stage: ``stages.joint``; solver: the optimiser and rounds.
        a0, c0: the start (1/rad, mm), > 0.
        loss: ``paper`` or ``likelihood`` (:data:`LOSSES`).
        weight_seeds: extra seeds of the likelihood's render variance.
        progress: called after every loss evaluation.
    """
    check_loss(loss)
    t0 = time.perf_counter()
    lo_a, hi_a = bounds_log(stage.a_bounds, "stages.joint.a_bounds")
    lo_c, hi_c = bounds_log(stage.c_bounds_mm, "stages.joint.c_bounds_mm")
    lam = float(stage.slope_weight)
    every = bool(stage.eq6_all_distances)
    likelihood = loss == "likelihood"

    def loss_fn(x: torch.Tensor) -> torch.Tensor:
        if likelihood:
            return joint_residuals_weighted(problem, x[0].exp().float(), x[1].exp().float())
        return joint_residuals(problem, x[0].exp().float(), x[1].exp().float(), lam, every)

    x, history = _rounds(
        problem,
        solver,
        loss_fn,
        np.array([math.log(a0), math.log(c0)]),
        np.array([lo_a, lo_c]),
        np.array([hi_a, hi_c]),
        int(stage.iterations),
        stage.lr,
        [(0.0, d) for d in problem.distances_mm],
        lambda x: (math.exp(x[0]), math.exp(x[1])),
        progress,
        weight_seeds if likelihood else None,
    )
    a, c = math.exp(x[0]), math.exp(x[1])
    with torch.no_grad():
        total, comp = joint_loss(problem, a, c, lam, every)
        if likelihood:
            total = (joint_residuals_weighted(problem, a, c) ** 2).sum()
            comp["chi2"] = float(total)
    return StageResult(
        params={"a": a, "c_mm": c},
        loss=float(total),
        components=comp,
        history=history,
        evaluations=len(history) + 1,
        seconds=time.perf_counter() - t0,
        method="search" if solver.exact else "gradient",
    )


# ---------------------------------------------------------------------------------------------
# Stage 2
# ---------------------------------------------------------------------------------------------


def fix_oblique_camera_blur(problem: FitProblem, a0: float, c_mm: float) -> float | None:
    """With ``fit.camera_blur``: holds every oblique point's camera blur at the median of the
    0-degree points' (profiled at stage 1's estimate) and returns that variance (mm^2), or None.

    An oblique angle has one curve: its a and a free blur of its own cannot be told apart (the
    fit runs a to its bound). The session's typical camera blur is the better guess; what the
    photo's own focus adds beyond it goes into that angle's a, as it would without the option.
    """
    if not problem.camera_blur:
        return None
    s0 = [camera_blur_at(problem, 0.0, d, a0, c_mm).s_mm2 for d in problem.distances_mm]
    s = float(np.median(s0))
    for angle in problem.angles_deg:
        if angle != 0.0:
            problem.state.camera_blur_fixed[point(angle, problem.shortest_at(angle))] = s
    return s


def angle_residuals(problem: FitProblem, angle: float, a: Scalar, c_mm: float) -> torch.Tensor:
    """``(K,)`` residuals ``(y_i - t_i) / sqrt(K)`` of Eq. 6 at ``angle``, shortest distance."""
    curve = rendered_curve(problem, angle, problem.shortest_at(angle), a, c_mm)
    target = torch.from_numpy(problem.target(angle, problem.shortest_at(angle)).mtf)
    return (curve[1:] - target[1:]) / math.sqrt(target.numel() - 1)


def angle_loss(problem: FitProblem, angle: float, a: Scalar, c_mm: float) -> torch.Tensor:
    """Eq. 6 at ``angle`` and the shortest floating distance."""
    curve = rendered_curve(problem, angle, problem.shortest_at(angle), a, c_mm)
    target = torch.from_numpy(problem.target(angle, problem.shortest_at(angle)).mtf)
    return mtf_curve_loss(curve[1:], target[1:])


def fit_angle(
    problem: FitProblem,
    stage: AngleStageConfig,
    solver: SolverSettings,
    angle: float,
    a0: float,
    c_mm: float,
    *,
    loss: str = "paper",
    weight_seeds: int = 2,
    progress: Progress | None = None,
) -> StageResult:
    """Stage 2 at one angle: a with c_mm fixed (Eq. 6, or the angle's chi^2 with ``likelihood``)."""
    check_loss(loss)
    t0 = time.perf_counter()
    lo, hi = bounds_log(stage.a_bounds, "stages.per_angle.a_bounds")
    likelihood = loss == "likelihood"
    point = [(angle, problem.shortest_at(angle))]

    def loss_fn(x: torch.Tensor) -> torch.Tensor:
        if likelihood:
            return angle_residuals_weighted(problem, angle, x[0].exp().float(), c_mm)
        return angle_residuals(problem, angle, x[0].exp().float(), c_mm)

    if likelihood:
        update_weights(problem, point, a0, c_mm, weight_seeds)
    # Coarse scan first: oblique MTF curves have notches, so Eq. 6 can have side minima
    # that a local step from the previous angle's a would fall into.
    n, step = int(stage.scan_points), float(stage.scan_step)
    if n > 1:
        grid = [min(max(math.log(a0) + step * (k - (n - 1) / 2), lo), hi) for k in range(n)]
        with torch.no_grad():
            scan = [float((loss_fn(torch.tensor([x], dtype=torch.float64)) ** 2).sum()) for x in grid]
        a0 = math.exp(grid[int(np.argmin(scan))])

    x, history = _rounds(
        problem,
        solver,
        loss_fn,
        np.array([math.log(a0)]),
        np.array([lo]),
        np.array([hi]),
        int(stage.iterations),
        stage.lr,
        point,
        lambda x: (math.exp(x[0]), c_mm),
        progress,
        weight_seeds if likelihood else None,
    )
    a = math.exp(x[0])
    with torch.no_grad():
        eq6 = float(angle_loss(problem, angle, a, c_mm))
        comp = {"eq6": eq6}
        total = eq6
        if likelihood:
            total = float((angle_residuals_weighted(problem, angle, a, c_mm) ** 2).sum())
            comp["chi2"] = total
    return StageResult(
        params={"a": a},
        loss=total,
        components=comp,
        history=history,
        evaluations=len(history) + 1,
        seconds=time.perf_counter() - t0,
        method="search" if solver.exact else "gradient",
    )


# ---------------------------------------------------------------------------------------------
# Stage 3
# ---------------------------------------------------------------------------------------------


def rendered_ratio(
    problem: FitProblem, angle: float, a: Scalar, c_mm: Scalar, mu: Scalar, source_view: torch.Tensor
) -> torch.Tensor:
    """Luminance ratio of the fit's render over the capture's bright-side mask (Eq. 8).

    With ``scene.surface_reflection`` (the default; captures hold the sheet's surface
    ghost) and no stray paths in the render, the ghost's own ratio is added: a constant of
    (a, c_mm, mu), largest at 0 deg and short distances (airr.render.stray).
    """
    target = problem.target(angle, problem.shortest_at(angle))
    img = render(problem, angle, problem.shortest_at(angle), a, c_mm, mu)
    ratio = luminance_ratio(img.to(torch.float64), source_view, torch.from_numpy(target.mask))
    return ratio + _surface_ghost(problem, angle, source_view)


def _surface_ghost(problem: FitProblem, angle: float, source_view: torch.Tensor) -> torch.Tensor | float:
    """The surface ghost's ratio that :func:`rendered_ratio` adds (0 when the render traces it)."""
    dist = problem.shortest_at(angle)
    if adds_surface_ghost(problem, angle, dist):
        return surface_ghost_ratio(problem.scene_for(angle, dist), source_view, problem.target(angle, dist).mask)
    return 0.0


#: Range of the render mu :func:`estimate_render_mu` sets (mu's own range, kept off 0).
RENDER_MU_RANGE = (1e-3, 1.0)


def estimate_render_mu(problem: FitProblem, angle: float, a: float, c_mm: float, *, source_spp: int = 64) -> float | None:
    """Sets the mu the MTF stages render ``angle``'s points at to the captures' own, from Eq. 8.

    The fit adds the sheet's surface ghost to its images, and the ghost does not scale with mu
    while the retro image does: rendered at any other mu, the ghost's share of the fit's image
    is not the captures', and the MTF curves differ by it: a dim sheet's fit then reads a and
    c_mm low, a bright one's high (measured in docs/fitting.md, "The ghost's share").
    Eq. 8's ratio is linear in mu, r(mu) = mu (r(1) - g) + g with g the ghost's ratio, so one
    render at mu = 1 and the source view give mu = (r_measured - g) / (r(1) - g) at (a, c_mm),
    where the ratio's weak dependence on a and c_mm is the only approximation.

    Returns:
        The mu set (clamped to :data:`RENDER_MU_RANGE`), or None where nothing is set: no
        ghost is added at ``angle``, or no source capture gives Eq. 8's ratio there.
    """
    dist = problem.shortest_at(angle)
    target = problem.target(angle, dist)
    if target.ratio is None or not adds_surface_ghost(problem, angle, dist):
        return None
    with torch.no_grad():
        src = source_view(problem, angle, int(source_spp))
        r1 = float(rendered_ratio(problem, angle, a, c_mm, 1.0, src))
        g = float(_surface_ghost(problem, angle, src))
    if not (math.isfinite(r1) and r1 > g):
        return None
    mu = min(max((float(target.ratio) - g) / (r1 - g), RENDER_MU_RANGE[0]), RENDER_MU_RANGE[1])
    problem.state.set_render_mu(angle, mu)
    return mu


def source_view(problem: FitProblem, angle: float, spp: int) -> torch.Tensor:
    """The fit's render of the direct source view at ``angle`` (denominator of Eq. 8)."""
    return render_source(problem.scene_for(angle, problem.shortest_at(angle)), spp=int(spp)).to(torch.float64)


def fit_reflectance(
    problem: FitProblem,
    stage: ReflectanceStageConfig,
    angle: float,
    a: float,
    c_mm: float,
    mu0: float,
    *,
    source_spp: int = 64,
    progress: Progress | None = None,
) -> StageResult:
    """Stage 3 at one angle: mu by Eq. 8.

    Gauss-Newton on the residual r_cg(mu) - r_real: each step renders with mu attached,
    takes d r_cg / d mu by autograd and moves mu by -residual / derivative (clamped to
    [1e-4, 1]); r_cg is linear in mu, so this converges to ``tol`` in two or three renders.
    ``components`` also holds ``dratio_dmu`` (the last step's derivative) and
    ``ratio_rendered_stderr`` (the final render's Monte Carlo standard error of the ratio).

    Raises:
        FitDataError: without a source capture at ``angle`` (Eq. 8 needs it).
    """
    t0 = time.perf_counter()
    target = problem.target(angle, problem.shortest_at(angle))
    if target.ratio is None:
        raise FitDataError(f"airr-fit: no source capture at {angle:g} deg for Eq. 8.")
    src = source_view(problem, angle, int(source_spp))
    mu = min(max(float(mu0), 1e-4), 1.0)
    history: list[float] = []
    d = math.nan
    for it in range(int(stage.max_iterations)):
        mu_t = torch.tensor(mu, dtype=torch.float32, requires_grad=True)
        r = rendered_ratio(problem, angle, a, c_mm, mu_t, src)
        loss = reflectance_loss(r, target.ratio)
        (drdmu,) = torch.autograd.grad(r, mu_t)
        history.append(float(loss))
        if progress:
            progress(it + 1, float(loss))
        d = float(drdmu)
        if not (math.isfinite(d) and d > 0):
            raise FitDataError(f"airr-fit: the luminance ratio does not grow with mu at {angle:g} deg (d r/d mu = {d!r}).")
        step = (float(r) - target.ratio) / d
        new = min(max(mu - step, 1e-4), 1.0)
        done = abs(new - mu) < float(stage.tol)
        mu = new
        if done:
            break
    with torch.no_grad():
        img = render(problem, angle, problem.shortest_at(angle), a, c_mm, mu)
        mask = torch.from_numpy(target.mask)
        r = luminance_ratio(img.to(torch.float64), src, mask) + _surface_ghost(problem, angle, src)
    loss = float(reflectance_loss(r, target.ratio))
    r_se = ratio_stderr(img.double().numpy(), src.numpy(), target.mask, float(r))
    return StageResult(
        params={"mu": mu},
        loss=loss,
        components={"eq8": loss, "ratio_measured": float(target.ratio), "ratio_rendered": float(r),
                    "dratio_dmu": d, "ratio_rendered_stderr": r_se},
        history=history,
        evaluations=len(history) + 1,
        seconds=time.perf_counter() - t0,
        method="gauss-newton",
    )
