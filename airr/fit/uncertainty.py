"""Uncertainty of the fitted parameters: curvature of the chi^2 at the estimate, a profile
likelihood for c_mm, and the words that say what the data cannot pin down.

Whatever loss the stages minimised (``fit.loss``), the uncertainty is that of the data: the
chi^2 of the whitened MTF residuals (:mod:`airr.fit.likelihood`) at the estimate.

* **Curvature.** In log-parameters x, ``cov = s (J^T J)^-1`` with J the Jacobian of the
  whitened residuals (forward common-random-number differences) and
  ``s = max(1, chi^2 / dof)``: when the residuals scatter more than their measured noise
  (model mismatch, noise the covariance does not hold), the intervals widen by sqrt(s) and
  the result says so (``chi2_scale``). A parameter's interval is ``x +- z sigma_x`` (z the
  normal quantile of ``fit.interval_level``), mapped back to the parameter (so it is
  asymmetric in a and c_mm); its standard error is ``value x sigma_x``.
* **Profile of c_mm.** The a-c valley is curved, so the quadratic model can misjudge c_mm's
  interval: at the curvature interval's two ends (and at the vertex of the parabola through
  them and the estimate, when the profile's minimum lies away from the estimate) log a is
  re-minimised (a Gauss-Newton step with the estimate's Jacobian, started on the valley's
  line), and the interval is where the profile chi^2 stays within ``s x chi2_1(level)`` of
  its minimum (2.706 s at 90 %): a quadratic rise from the minimum to the next point, linear
  beyond, a bracket across which the profile rose more than twice the limit being halved first
  (up to four times); a side whose profile has not risen enough is extended outwards by
  ``fit.profile_span`` curvature standard errors (up to three times), and stops
  (``touches_bound``) at the stage's bound on c_mm.
* **a at 0 degrees** shares the valley with c_mm: its interval is the curvature's, widened
  where c_mm's profile interval reaches farther along the valley: on each side
  ``hypot(delta log a_valley, z sigma_a|c)``, with ``delta log a_valley`` the profile's
  re-minimised log a at that end of c_mm's interval and ``sigma_a|c`` a's spread at fixed c_mm.
  For a quadratic chi^2 this is the curvature's interval again.
* **Stage 2** (a per angle, c_mm fixed there): the angle's own curvature in log a, plus c_mm's
  interval (the profile's, asymmetric) carried through the angle's a-c coupling: on each side
  ``hypot(s delta log c, z sigma_a|c)``, ``s = d log a / d log c``; the standard error uses
  the curvature's ``s^2 var(log c)``.
* **Stage 3** (mu): the luminance ratios' standard errors (pixel spread of both bright
  regions, captured and rendered) over d ratio / d mu.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Callable

import numpy as np
import torch
from scipy import stats

__all__ = [
    "Curvature",
    "Profile",
    "chi2_dof",
    "curvature",
    "level_quantile",
    "normal_quantile",
    "profile_log_c",
]

#: Forward-difference step of the curvature's Jacobian (log-parameter): the fit's own fd_step.
JACOBIAN_STEP = 0.02
#: Step in log c_mm of an oblique angle's a-c coupling (c_mm is fixed there, so only the
#: slope d log a / d log c is taken from it): wider than :data:`JACOBIAN_STEP` because a small
#: step leaves the slope at the level of the renders' rounding (docs/benchmarks.md, "Figures
#: behind the fit's constants").
COUPLING_STEP = 0.1

Residuals = Callable[[np.ndarray], torch.Tensor]


def chi2_dof(r: torch.Tensor, n_params: int) -> tuple[float, int]:
    """``(chi^2, degrees of freedom)`` of whitened residuals ``r`` with ``n_params`` fitted."""
    return float((r.detach() ** 2).sum()), max(int(r.numel()) - int(n_params), 1)


def level_quantile(level: float, dof: int = 1) -> float:
    """The chi^2 quantile of ``dof`` degrees of freedom at ``level`` (e.g. 2.706 at 0.9, dof 1).

    One and two degrees of freedom (the fit's intervals and regions) use their closed forms,
    ``(sqrt(2) erfinv(level))^2`` and ``-2 log(1 - level)``; any other ``dof`` goes to
    :func:`scipy.stats.chi2.ppf` (which agrees with the closed forms to about 1e-14 but not
    to the last digit, and the fit's intervals are kept the same to the last digit).

    Raises:
        ValueError: ``level`` outside (0, 1) or ``dof`` < 1.
    """
    if not (0.0 < float(level) < 1.0) or int(dof) != dof or dof < 1:
        raise ValueError(f"airr.fit.uncertainty.level_quantile(): level={level!r}, dof={dof!r}; allowed: "
                         "0 < level < 1 and an integer dof >= 1.")
    if dof == 1:
        z = math.sqrt(2.0) * _erfinv(level)
        return z * z
    if dof == 2:
        return -2.0 * math.log(1.0 - level)
    return float(stats.chi2.ppf(float(level), int(dof)))


def _erfinv(y: float) -> float:
    return float(torch.special.erfinv(torch.tensor(y, dtype=torch.float64)))


def normal_quantile(level: float) -> float:
    """Two-sided normal quantile: 1.645 at ``level`` 0.9."""
    return math.sqrt(level_quantile(level, 1))


@dataclass
class Curvature:
    """The chi^2's quadratic model at the estimate (log-parameters).

    Attributes:
        x: ``(n,)`` the estimate (log a, log c_mm or log a alone).
        jacobian: ``(M, n)`` of the whitened residuals.
        chi2, dof: chi^2 at ``x`` and its degrees of freedom (M - n).
        scale: ``max(1, chi2 / dof)``, applied to ``covariance``.
        covariance: ``(n, n)`` of ``x``, scaled.
    """

    x: np.ndarray
    jacobian: np.ndarray
    chi2: float
    dof: int
    scale: float
    covariance: np.ndarray
    residuals: np.ndarray | None = None  #: ``(M,)`` the whitened residuals at ``x``

    def step_in_sigma(self, held: tuple[int, ...] = ()) -> np.ndarray:
        """``(n,)`` the Gauss-Newton step from ``x``, ``-(J^T J)^+ J^T r``, in standard errors.

        At a minimum of the chi^2 it is zero; an optimiser stopped short leaves a step that the
        curvature itself says would lower the chi^2. Zeros without residuals.

        ``held``: parameters on a bound. The step is then taken in the others alone, in their
        standard errors with the held ones fixed (0 for a held one): where the chi^2 falls
        beyond a bound, the free step would carry the others along a move the bound forbids.
        """
        if self.residuals is None:
            return np.zeros(self.x.size)
        free = np.array([k not in held for k in range(self.x.size)])
        out = np.zeros(self.x.size)
        if not free.any():
            return out
        j = self.jacobian[:, free]
        inverse = np.linalg.pinv(j.T @ j)  # with nothing held, covariance / scale
        step = -inverse @ (j.T @ self.residuals)
        sigma = np.sqrt(np.clip(np.diag(self.scale * inverse), 0.0, None))
        out[free] = np.where(sigma > 0, step / np.where(sigma > 0, sigma, 1.0), 0.0)
        return out

    @property
    def sigma(self) -> np.ndarray:
        """``(n,)`` standard errors of the log-parameters."""
        return np.sqrt(np.clip(np.diag(self.covariance), 0.0, None))


def curvature(
    residuals: Residuals, x: np.ndarray, step: float | tuple[float, ...] = JACOBIAN_STEP, nuisance: int = 0
) -> Curvature:
    """:class:`Curvature` of ``sum residuals(x)^2`` at ``x``.

    Forward common-random-number differences (n + 1 evaluations), the same the fit's own
    metric uses: the renders' Monte Carlo error is common to both ends and cancels.
    ``step`` is one step for every parameter or one per parameter. ``nuisance``: parameters
    the residuals profile out inside (:mod:`airr.fit.camera_blur`), counted in the dof.
    """
    x = np.asarray(x, dtype=np.float64)
    steps = np.broadcast_to(np.asarray(step, dtype=np.float64), x.shape)
    with torch.no_grad():
        r0 = residuals(x).double()
        cols = []
        for i in range(x.size):
            xp = x.copy()
            xp[i] += steps[i]
            cols.append(((residuals(xp).double() - r0) / steps[i]).numpy())
    jac = np.stack(cols, axis=1)
    chi2, dof = chi2_dof(r0, x.size + int(nuisance))
    scale = max(1.0, chi2 / dof)
    jtj = jac.T @ jac
    cov = scale * np.linalg.pinv(jtj)
    return Curvature(x=x, jacobian=jac, chi2=chi2, dof=dof, scale=scale, covariance=cov, residuals=r0.numpy())


@dataclass
class Profile:
    """The profile chi^2 of log c_mm (a re-minimised at each point).

    Attributes:
        log_c: grid points (log mm); chi2: the profile there; log_a: the re-minimised log a.
        interval: ``(lo, hi)`` of c_mm (mm) at the level; touches_bound: an end is a bound.
        threshold: the chi^2 rise that bounds the interval (``s x chi2_1(level)``).
        minimum: the smallest chi^2 seen (the estimate's or a grid point's); log_c_min: where.
    """

    log_c: list[float] = field(default_factory=list)
    chi2: list[float] = field(default_factory=list)
    log_a: list[float] = field(default_factory=list)
    interval: tuple[float, float] = (math.nan, math.nan)
    touches_bound: bool = False
    open_ended: bool = False  #: an end was not reached within the extended grid (wider still)
    threshold: float = math.nan
    minimum: float = math.nan
    log_c_min: float = math.nan


def profile_log_c(
    residuals: Residuals,
    cur: Curvature,
    level: float,
    bounds_log_c: tuple[float, float],
    span: float = 2.5,
    steps: int = 1,
    max_extend: int = 3,
    max_refine: int = 4,
) -> Profile:
    """Profile of log c_mm around ``cur.x`` = (log a, log c_mm) (module docstring).

    Args:
        residuals: whitened residuals of ``(log a, log c_mm)``.
        cur: the curvature at the estimate (its Jacobian starts each point's Gauss-Newton).
        level: confidence level (0.9).
        bounds_log_c: the stage's bounds on log c_mm.
        span: how far (curvature standard errors of log c_mm) a side is extended each time
            the profile has not risen enough, and the farthest the vertex point may lie.
        steps: Gauss-Newton steps in log a per point (each one more evaluation).
        max_extend: how many times a side may be extended outwards.
        max_refine: how many times a side's bracket may be halved where the profile rose
            more than twice the threshold across it (one evaluation each).
    """
    ja, jc = cur.jacobian[:, 0], cur.jacobian[:, 1]
    jaa = float(ja @ ja)
    slope = -float(ja @ jc) / jaa if jaa > 0 else 0.0  # d log a / d log c along the valley
    xa, xc = float(cur.x[0]), float(cur.x[1])
    sig = max(float(cur.sigma[1]), 1e-3)
    lo_b, hi_b = bounds_log_c
    prof = Profile(threshold=cur.scale * level_quantile(level, 1))
    cache: dict[float, float] = {}

    def point(lc: float) -> float:
        lc = min(max(lc, lo_b), hi_b)
        if lc in cache:
            return cache[lc]
        la = xa + slope * (lc - xc)
        best, best_la = math.inf, la
        with torch.no_grad():
            for it in range(steps + 1):
                r = residuals(np.array([la, lc])).double().numpy()
                chi2 = float(r @ r)
                if chi2 < best:
                    best, best_la = chi2, la
                if it < steps and jaa > 0:
                    la = la - float(ja @ r) / jaa
        cache[lc] = best
        prof.log_c.append(lc)
        prof.chi2.append(best)
        prof.log_a.append(best_la)
        return best

    # First the quadratic model's own interval ends; then the vertex of the parabola through
    # them and the estimate, if the profile's minimum lies away from the estimate.
    z = math.sqrt(level_quantile(level, 1))
    for s_ in (-1, 1):
        point(xc + s_ * z * sig)
    (l0, c0), (l1, c1), (l2, c2) = sorted([(xc, cur.chi2), *cache.items()])
    den = (l0 - l1) * (l0 - l2) * (l1 - l2)
    if den != 0:
        qa = (l2 * (c1 - c0) + l1 * (c0 - c2) + l0 * (c2 - c1)) / den
        qb = (l2 * l2 * (c0 - c1) + l1 * l1 * (c2 - c0) + l0 * l0 * (c1 - c2)) / den
        if qa > 0:
            vertex = -qb / (2 * qa)
            if abs(vertex - xc) > 0.3 * sig:
                point(min(max(vertex, xc - span * sig), xc + span * sig))
    chi2_hat = cur.chi2

    def crossing(direction: int) -> tuple[float, str]:
        """log c where the profile rises through the limit on one side of its minimum, and how
        it ended: ``""`` (crossed), ``"bound"`` (reached the bound first) or ``"open"`` (not
        reached within the extended grid)."""
        ext = 0
        refined = 0
        while True:
            allpts = {xc: chi2_hat, **cache}
            l_min = min(allpts, key=allpts.get)
            limit = allpts[l_min] + prof.threshold
            pts = sorted(((lc, c2) for lc, c2 in allpts.items() if (lc - l_min) * direction >= 0),
                         key=lambda p: abs(p[0] - l_min))
            bracket = None
            for k, ((l0, c0), (l1, c1)) in enumerate(zip(pts, pts[1:])):
                if c0 <= limit < c1:
                    bracket = (k, l0, c0, l1, c1)
                    break
            if bracket is not None:
                k, l0, c0, l1, c1 = bracket
                # a bracket whose far end rose far beyond the limit (a steep wall, e.g. a weak c_mm
                # next to a wide curvature step) says little about where it is crossed: halve it
                if c1 - c0 > 2.0 * prof.threshold and refined < max_refine and abs(l1 - l0) > 1e-3:
                    refined += 1
                    point(0.5 * (l0 + l1))
                    continue
                if k == 0:  # from the minimum: the quadratic rise, exact for a parabola
                    return l0 + (l1 - l0) * math.sqrt((limit - c0) / (c1 - c0)), ""
                return l0 + (limit - c0) / (c1 - c0) * (l1 - l0), ""
            far = pts[-1][0]
            bound = hi_b if direction > 0 else lo_b
            if abs(far - bound) < 1e-12:
                return bound, "bound"
            if ext >= max_extend:
                return far, "open"
            ext += 1
            point(far + direction * span * sig)

    lo, lo_end = crossing(-1)
    hi, hi_end = crossing(+1)
    allpts = {xc: chi2_hat, **cache}
    prof.log_c_min = float(min(allpts, key=allpts.get))
    prof.minimum = float(allpts[prof.log_c_min])
    prof.interval = (math.exp(lo), math.exp(hi))
    prof.touches_bound = "bound" in (lo_end, hi_end)
    prof.open_ended = "open" in (lo_end, hi_end)
    order = np.argsort(prof.log_c)
    prof.log_c = [prof.log_c[i] for i in order]
    prof.chi2 = [prof.chi2[i] for i in order]
    prof.log_a = [prof.log_a[i] for i in order]
    return prof
