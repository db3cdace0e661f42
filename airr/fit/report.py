"""From the stages' results to a :class:`airr.fit.result.FitResult`: every parameter's
uncertainty (:mod:`airr.fit.uncertainty`), the identification verdict in words, the paper's
image-plane convention for a, and the curves behind the plots.
"""
from __future__ import annotations

import logging
import math
from dataclasses import dataclass
from typing import Any, Callable

import numpy as np
import torch

from airr.fit.config import FitConfig
from airr.fit.data import FitData
from airr.fit.fit_scene import clearance_parameters
from airr.fit.fitproblem import FitProblem, blur_mtf
from airr.fit.information import cramer_rao
from airr.fit.camera_blur import BlurEstimate
from airr.fit.likelihood import angle_residuals_weighted, camera_blur_at, joint_residuals_weighted, update_weights
from airr.fit.losses import mean_mtf
from airr.fit.points import point
from airr.fit.rendering import rendered_curve
from airr.fit.result import AngleResult, FitResult
from airr.fit.stages import StageResult
from airr.fit.uncertainty import (
    COUPLING_STEP,
    JACOBIAN_STEP,
    Curvature,
    Profile,
    curvature,
    normal_quantile,
    profile_log_c,
)

log = logging.getLogger("airr.fit")

__all__ = ["JointIntervals", "assemble", "joint_intervals", "path_length_mm"]


def path_length_mm(problem: FitProblem, angle: float) -> float:
    """Sheet -> image centre along the line of sight at ``angle`` and the shortest distance (mm):
    ``(d_rr + L) / cos(angle)`` (the R of the paper's image-plane ``a / R``)."""
    sc = problem.scene_for(angle, problem.shortest_at(angle))
    return float(sc.path_length_mm / math.cos(math.radians(float(angle))))


def _log_interval(value: float, sigma_log: float, z: float) -> list[float]:
    return [value * math.exp(-z * sigma_log), value * math.exp(z * sigma_log)]


def _valley_interval(value: float, shifts_log: list[float], z_sigma_cond: float) -> list[float]:
    """``[lo, hi]`` of a parameter that follows c_mm's interval along the a-c valley: on each
    side the largest valley shift in log (``shifts_log``, at c_mm's two ends) combined with its
    own spread at fixed c_mm, ``hypot(shift, z sigma_a|c)`` (uncertainty module docstring)."""
    lo, hi = min(*shifts_log, 0.0), max(*shifts_log, 0.0)
    return [value * math.exp(-math.hypot(lo, z_sigma_cond)), value * math.exp(math.hypot(hi, z_sigma_cond))]


@dataclass
class JointIntervals:
    """Stage 1's intervals at ``fit.interval_level`` (:func:`joint_intervals`)."""

    curvature: Curvature
    c_interval: list[float]  #: c_mm's (the profile's where computed), within the bounds
    a_interval: list[float]  #: a's at 0 degrees, following c_mm's along the valley
    method: str  #: "profile" or "curvature"
    touches_bound: bool
    open_ended: bool
    sigma_log_a_given_c: float
    c_interval_curvature: list[float]
    profile: Profile | None = None


def joint_intervals(
    residuals: Callable[[np.ndarray], torch.Tensor],
    a: float,
    c_mm: float,
    level: float,
    c_bounds_mm: tuple[float, float],
    profile: bool = True,
    span: float = 1.5,
    nuisance: int = 0,
) -> JointIntervals:
    """c_mm's and a's intervals of stage 1 from the whitened residuals at the estimate.

    ``residuals(x)`` are the whitened stage-1 residuals at x = (log a, log c_mm); (a, c_mm) is
    the estimate. The curvature gives the covariance; with ``profile`` c_mm's interval is its
    profile likelihood's (:func:`airr.fit.uncertainty.profile_log_c`); a's follows it along
    the valley (uncertainty module docstring). ``nuisance``: parameters the residuals profile
    out (:func:`airr.fit.uncertainty.curvature`). Pure: a linear-Gaussian problem run through it
    has intervals whose coverage is known (the tests check 90 %).
    """
    z = normal_quantile(level)
    lo_c, hi_c = (float(b) for b in c_bounds_mm)
    cur = curvature(residuals, np.array([math.log(a), math.log(c_mm)]), nuisance=nuisance)
    sig_la, sig_lc = (float(v) for v in cur.sigma)
    c_interval = _log_interval(c_mm, sig_lc, z)
    curv_interval = [max(c_interval[0], lo_c), min(c_interval[1], hi_c)]
    method, prof = "curvature", None
    touches = c_interval[0] <= lo_c or c_interval[1] >= hi_c
    open_ended = False
    if profile:
        prof = profile_log_c(residuals, cur, level, (math.log(lo_c), math.log(hi_c)), span=span)
        c_interval = list(prof.interval)
        method = "profile"
        touches = prof.touches_bound
        open_ended = prof.open_ended
    c_interval = [max(c_interval[0], lo_c), min(c_interval[1], hi_c)]
    ja = cur.jacobian[:, 0]
    sig_la_cond = math.sqrt(cur.scale / float(ja @ ja)) if float(ja @ ja) > 0 else math.inf
    a_interval = _log_interval(a, sig_la, z)
    if prof is not None:
        lc_pts = [math.log(c_mm), *prof.log_c]
        la_pts = [math.log(a), *prof.log_a]
        order = np.argsort(lc_pts)
        lc_s, la_s = np.asarray(lc_pts)[order], np.asarray(la_pts)[order]
        ends = [float(np.interp(math.log(c), lc_s, la_s)) - math.log(a) for c in c_interval]
        valley = _valley_interval(a, ends, z * sig_la_cond)
        a_interval = [min(a_interval[0], valley[0]), max(a_interval[1], valley[1])]
    return JointIntervals(cur, c_interval, a_interval, method, bool(touches), bool(open_ended), sig_la_cond,
                          curv_interval, prof)


def assemble(
    problem: FitProblem,
    data: FitData,
    cfg: FitConfig,
    joint: StageResult,
    per_angle: dict[float, StageResult],
    refl: dict[float, StageResult | None],
) -> FitResult:
    """The :class:`airr.fit.result.FitResult` of the stages' results (module docstring)."""
    opts = cfg.fit
    level = float(opts.interval_level)
    z = normal_quantile(level)
    seeds = int(opts.variance_seeds)
    a0, c_mm = float(joint.params["a"]), float(joint.params["c_mm"])
    angles = problem.angles_deg
    notes: list[str] = list(problem.notes)
    unc: dict[str, Any] = {"level": level, "loss": str(opts.loss)}

    # Stage 1: (log a, log c) ------------------------------------------------------------------
    pts0 = [(0.0, d) for d in problem.distances_mm]
    if str(opts.loss) != "likelihood" or any(point(*p) not in problem.state.whiteners for p in pts0):
        update_weights(problem, pts0, a0, c_mm, seeds)  # the likelihood's last round has them

    def r_joint(x: np.ndarray) -> torch.Tensor:
        return joint_residuals_weighted(problem, math.exp(x[0]), math.exp(x[1]))

    lo_c, hi_c = (float(b) for b in cfg.stages.joint.c_bounds_mm)

    iv = joint_intervals(r_joint, a0, c_mm, level, (lo_c, hi_c), bool(opts.profile), float(opts.profile_span),
                         nuisance=len(pts0) if problem.camera_blur else 0)
    cur, prof, method = iv.curvature, iv.profile, iv.method
    sig_la, sig_lc = (float(v) for v in cur.sigma)
    c_interval, a0_interval, touches, open_ended = iv.c_interval, iv.a_interval, iv.touches_bound, iv.open_ended
    sig_la_cond = iv.sigma_log_a_given_c
    stage1 = {
        "chi2": cur.chi2, "dof": cur.dof, "chi2_scale": cur.scale,
        "covariance_log_a_log_c": cur.covariance.tolist(),
        "correlation_a_c": float(cur.covariance[0, 1] / max(sig_la * sig_lc, 1e-300)),
        "c_mm_interval_curvature": iv.c_interval_curvature,
    }
    if prof is not None:
        stage1["profile"] = {
            "c_mm": [math.exp(v) for v in prof.log_c], "chi2": prof.chi2, "a": [math.exp(v) for v in prof.log_a],
            "threshold": prof.threshold, "minimum": prof.minimum, "open_ended": prof.open_ended,
            "c_mm_at_minimum": math.exp(prof.log_c_min),
        }
        rise = cur.chi2 - prof.minimum
        if rise > prof.threshold:
            notes.append(
                f"the estimate c_mm = {c_mm:.4g} lies outside the data's own {100 * level:.0f} % interval: its chi^2 "
                f"is {rise:.3g} above the profile's minimum at c_mm = {math.exp(prof.log_c_min):.4g} "
                f"(threshold {prof.threshold:.3g}; fit.loss={opts.loss} minimises another loss than the chi^2)."
            )
    stage1["c_mm_interval_method"] = method
    c_bound = _c_bound_note(cfg, c_mm)
    on_bound = (_a_bound_note(cfg, 0.0, a0) is not None, c_bound is not None)
    step = cur.step_in_sigma(held=tuple(k for k, b in enumerate(on_bound) if b))
    stage1["gauss_newton_step_sigma"] = [float(v) for v in step]
    stalled = [name for name, z, bound in zip(("log a", "log c_mm"), step, on_bound) if abs(z) > CONVERGED_SIGMA
               and not bound]
    stage1["converged"] = not stalled
    if stalled:
        notes.append(
            "stage 1 did not converge: one more Gauss-Newton step from the estimate would move "
            + ", ".join(f"{n} by {z:+.2g} standard errors" for n, z in zip(("log a", "log c_mm"), step))
            + f" (allowed {CONVERGED_SIGMA:g}); the estimate is where the optimiser stopped, not the chi^2's "
            "minimum. Raise stages.joint.iterations or render.correction_rounds, or start nearer "
            "(retroreflector.a, retroreflector.c_mm)."
        )
    dlc = (math.log(c_interval[0]) - math.log(c_mm), math.log(c_interval[1]) - math.log(c_mm))
    stage1["a_interval_0deg"] = a0_interval
    stage1["sigma_log_a_given_c"] = sig_la_cond
    unc["stage1"] = stage1
    half = 0.5 * (c_interval[1] - c_interval[0]) / c_mm
    identified = bool(half <= float(opts.identified_rel_width) and not touches and not open_ended and c_bound is None)
    if cur.scale > 1.0:
        notes.append(
            f"stage 1: chi^2/dof = {cur.chi2 / cur.dof:.3g} at the estimate (the curves scatter more than their "
            f"measured noise: model mismatch or noise the covariance misses), so every interval is widened by "
            f"sqrt({cur.scale:.3g}) = {math.sqrt(cur.scale):.3g}."
        )
    if not identified:
        why = []
        if half > float(opts.identified_rel_width):
            why.append(f"its {100 * level:.0f} % interval [{c_interval[0]:.4g}, {c_interval[1]:.4g}] mm is "
                       f"+-{100 * half:.0f} % of the estimate (allowed {100 * float(opts.identified_rel_width):.0f} %)")
        if touches:
            why.append("the interval reaches a bound of stages.joint.c_bounds_mm")
        if open_ended:
            why.append("the profile did not rise enough within the searched range (wider still)")
        if c_bound is not None:
            why.append(c_bound)
        blur = c_mm * a0 / (math.pi * problem.scene.replace(floating_distance_mm=problem.shortest_mm).path_length_mm)
        if problem.camera_blur:
            cause = ("With fit.camera_blur the ray-shift blur, which does not change with the floating distance, "
                     "trades against every capture's own camera blur, which may not either: only the two blurs' "
                     "shapes tell them apart. Captures whose camera blur is known (a focus check on the display "
                     "itself) would pin c_mm down")
        else:
            cause = (f"The ray-shift blur against the diffraction blur is c a / (pi R) = {blur:.2f} at the shortest "
                     "distance; captures at a shorter floating distance or with more exposure (less noise) would "
                     "shrink the interval")
        notes.append(f"c_mm is not identified: {'; '.join(why)}. {cause}.")

    # CRB -------------------------------------------------------------------------------------
    if bool(opts.crb):
        crb, crb_note = _crb(data, a0, c_mm, refl, problem)
    else:
        crb, crb_note = None, ("fit.crb=false: the Cramer-Rao bound (airr.fit.cramer_rao, about 5 s) was not "
                               "computed; set fit.crb=true for c_mm_crb")
    unc["crb_note"] = crb_note

    # Stage 2: per angle ------------------------------------------------------------------------
    results: list[AngleResult] = []
    var_lc = sig_lc ** 2
    stage2: dict[str, Any] = {}
    for angle in angles:
        a = float(per_angle[angle].params["a"])
        if abs(angle) < 1e-9:
            sig = sig_la
            iv = a0_interval
        else:
            pt = [(angle, problem.shortest_at(angle))]
            if str(opts.loss) != "likelihood" or point(*pt[0]) not in problem.state.whiteners:
                update_weights(problem, pt, a, c_mm, seeds)

            def r_angle(x: np.ndarray, angle: float = angle) -> torch.Tensor:
                return angle_residuals_weighted(problem, angle, math.exp(x[0]), math.exp(x[1]))

            cu = curvature(r_angle, np.array([math.log(a), math.log(c_mm)]), step=(JACOBIAN_STEP, COUPLING_STEP),
                           nuisance=int(problem.camera_blur and point(*pt[0]) not in problem.state.camera_blur_fixed))
            ja, jc = cu.jacobian[:, 0], cu.jacobian[:, 1]
            jaa = float(ja @ ja)
            scale2 = max(1.0, cu.chi2 / max(cu.dof + 1, 1))  # one parameter (a) fitted here
            var_cond = scale2 / jaa if jaa > 0 else math.inf
            slope = -float(ja @ jc) / jaa if jaa > 0 else 0.0
            sig = math.sqrt(var_cond + slope * slope * var_lc)
            # c_mm's own interval (profile, asymmetric) carried through the angle's a-c coupling
            iv = _valley_interval(a, [slope * v for v in dlc], z * math.sqrt(var_cond))
            z_step = 0.0
            if cu.residuals is not None and jaa > 0 and math.isfinite(var_cond):
                z_step = -float(ja @ cu.residuals) / jaa / math.sqrt(var_cond)
            converged = abs(z_step) <= CONVERGED_SIGMA or _a_bound_note(cfg, angle, a) is not None
            stage2[f"{angle:g}"] = {"chi2": cu.chi2, "dof": cu.dof + 1, "chi2_scale": scale2,
                                    "sigma_log_a_given_c": math.sqrt(var_cond), "dlog_a_dlog_c": slope,
                                    "gauss_newton_step_sigma": z_step, "converged": converged}
            if not converged:
                notes.append(f"stage 2 at {angle:g} deg did not converge: one more Gauss-Newton step would move log a "
                             f"by {z_step:+.2g} standard errors (allowed {CONVERGED_SIGMA:g}); raise "
                             "stages.per_angle.iterations.")
            if scale2 > 1.0:
                notes.append(f"stage 2 at {angle:g} deg: chi^2/dof = {cu.chi2 / (cu.dof + 1):.3g}; a's interval is "
                             f"widened by {math.sqrt(scale2):.3g}.")
        bound_note = _a_bound_note(cfg, angle, a)
        for note in (bound_note, _clearance_note(problem, cfg, angle, a)):
            if note:
                notes.append(note)
        R = path_length_mm(problem, angle)
        entry = AngleResult(
            observation_angle_deg=float(angle), a=a, mu=None, a_stderr=a * sig, a_interval=iv,
            R_mm=R, a_per_mm=a / R, a_identified=bound_note is None,
        )
        r3 = refl.get(angle)
        if r3 is None:
            entry.mu_reason = (f"no source capture (direct view of the display) at {angle:g} deg: the luminance "
                               "ratio of Eq. 8 cannot be formed, so mu is not estimated")
        else:
            comp = r3.components
            mu = float(r3.params["mu"])
            se_m = _target_ratio_stderr(problem, angle)
            se_r = float(comp.get("ratio_rendered_stderr", math.nan))
            d = float(comp.get("dratio_dmu", math.nan))
            sig_mu = math.sqrt(se_m ** 2 + se_r ** 2) / d if d > 0 else math.nan
            entry.mu = mu
            entry.mu_stderr = sig_mu
            entry.mu_interval = [max(mu - z * sig_mu, 0.0), min(mu + z * sig_mu, 1.0)]
        results.append(entry)
    unc["stage2"] = stage2
    if problem.camera_blur:
        at = {0.0: (a0, cur.covariance, cur.scale)}
        for e in results:
            if abs(e.observation_angle_deg) > 1e-9:
                s2 = stage2[f"{e.observation_angle_deg:g}"]
                sig_a = e.a_stderr / e.a
                cov_ac = s2["dlog_a_dlog_c"] * var_lc
                at[e.observation_angle_deg] = (e.a, np.array([[sig_a**2, cov_ac], [cov_ac, var_lc]]), s2["chi2_scale"])
        unc["camera_blur"] = _camera_blurs(problem, c_mm, at, z)
        notes.append(
            "fit.camera_blur: each 0-degree capture point's curve carries its own Gaussian camera blur, profiled "
            "out of the chi^2 (uncertainty.camera_blur: sigma in mm at the image plane, with intervals); a and "
            "c_mm are shared, and their intervals include what the blurs can absorb. An oblique angle has one "
            "curve, where a and a blur of its own cannot be told apart: its blur is held at the 0-degree "
            "points' median, and what its photo's focus adds beyond that is in its a."
        )
    missing = [e.observation_angle_deg for e in results if e.mu is None]
    mu_reason = None
    if missing:
        mu_reason = (f"no source capture at {', '.join(f'{t:g}' for t in missing)} deg: Eq. 8 (mid-air / direct "
                     "view) cannot be formed there, so mu is null; a and c_mm are estimated as usual")
        notes.append(mu_reason)

    res = FitResult(
        c_mm=c_mm, angles=results, c_mm_stderr=c_mm * sig_lc, c_mm_interval=c_interval, c_mm_crb=crb,
        c_identified=identified, mu_reason=mu_reason, notes=notes, uncertainty=unc,
    )
    res.losses = {
        "stage1": {"total": joint.loss, **joint.components},
        "stage2": {f"{t:g}": per_angle[t].loss for t in angles},
        "stage3": {f"{t:g}": (refl[t].loss if refl.get(t) is not None else None) for t in angles},
    }
    res.loss_history = {
        "stage 1": joint.history,
        **{f"stage 2 ({t:g} deg)": per_angle[t].history for t in angles if per_angle[t].history},
        **{f"stage 3 ({t:g} deg)": refl[t].history for t in angles if refl.get(t) is not None},
    }
    res.methods = {"stage1": joint.method, "stage2": {f"{t:g}": per_angle[t].method for t in angles}}
    res.curves = _curves(problem, per_angle, c_mm)
    for line in notes:
        log.info("%s", line)
    return res


def _camera_blurs(
    problem: FitProblem, c_mm: float, at: dict[float, tuple[float, np.ndarray, float]], z: float
) -> dict[str, dict[str, Any]]:
    """Every point's camera blur at the estimate (``fit.camera_blur``): ``"angle deg, distance mm"`` ->
    sigma (mm), its interval at the level, at_zero.

    ``at``: angle -> (a there, the covariance of (log a, log c_mm), the stage's chi^2 scale). The
    interval is that of s = sigma^2: its variance at fixed (a, c_mm), scaled, plus what (a, c_mm)'s
    own covariance moves it by (its slopes by common-random-number differences: one render more
    per parameter and point), so a blur that trades against c_mm gets c_mm's uncertainty too.
    """
    out: dict[str, dict[str, Any]] = {}
    points = [(0.0, d) for d in problem.distances_mm] + [(t, problem.shortest_at(t)) for t in problem.angles_deg
                                                         if abs(t) > 1e-9]
    h = JACOBIAN_STEP
    for angle, dist in points:
        fixed = problem.state.camera_blur_fixed.get(point(angle, dist))
        if fixed is not None:  # held at the session's median (airr.fit.stages.fix_oblique_camera_blur)
            out[f"{angle:g} deg, {dist:g} mm"] = {"sigma_mm": math.sqrt(fixed), "sigma_interval_mm": None,
                                                  "at_zero": fixed == 0.0, "fixed": True}
            continue
        a, cov, scale = at[0.0 if abs(angle) < 1e-9 else angle]
        est = camera_blur_at(problem, angle, dist, a, c_mm)
        slopes = np.array([
            (camera_blur_at(problem, angle, dist, a * math.exp(h), c_mm).s_mm2 - est.s_mm2) / h,
            (camera_blur_at(problem, angle, dist, a, c_mm * math.exp(h)).s_mm2 - est.s_mm2) / h,
        ])
        var = scale * est.s_stderr_mm2**2 + float(slopes @ np.asarray(cov) @ slopes)
        marginal = BlurEstimate(est.s_mm2, math.sqrt(var), est.at_bound)
        out[f"{angle:g} deg, {dist:g} mm"] = {
            "sigma_mm": est.sigma_mm, "sigma_interval_mm": marginal.sigma_interval_mm(z), "at_zero": est.at_bound,
            "fixed": False,
        }
    return out


#: A stage has converged when one more Gauss-Newton step from its estimate moves no
#: parameter by more than this many of its standard errors: stopping short by less than
#: half an interval's sigma does not change what the interval says.
CONVERGED_SIGMA = 0.5


#: An estimate within this fraction of a bound is flagged not identified: the loss may still
#: fall beyond the bound, so the data do not pin the parameter down within the bounds.
BOUND_RTOL = 0.01


def _a_bound_note(cfg: FitConfig, angle: float, a: float) -> str | None:
    """A sentence when a stage's a ended within :data:`BOUND_RTOL` of one of its bounds, else None.

    There the loss may still fall beyond the bound, so a is not pinned down by the data within
    the bounds, and the curvature interval around the bound is not a confidence interval.
    """
    key = "joint" if abs(angle) < 1e-9 else "per_angle"
    lo, hi = (float(x) for x in getattr(cfg.stages, key).a_bounds)
    for side, b in (("lower", lo), ("upper", hi)):
        if abs(a / b - 1.0) <= BOUND_RTOL:
            wider = f"[{lo / 4:g}, {hi:g}]" if side == "lower" else f"[{lo:g}, {hi * 4:g}]"
            return (f"a at {angle:g} deg is not identified: it ended at the {side} bound {b:g} /rad of "
                    f"stages.{key}.a_bounds [{lo:g}, {hi:g}]; the data ask for a "
                    f"{'blurrier' if side == 'lower' else 'sharper'} lobe than the bounds allow (or the model does "
                    f"not describe these captures), and its interval is the curvature's at the bound, not a "
                    f"confidence interval. Widen the bounds with stages.{key}.a_bounds={wider} to let the data decide.")
    return None


def _c_bound_note(cfg: FitConfig, c_mm: float) -> str | None:
    """A sentence when stage 1's c_mm ended within :data:`BOUND_RTOL` of a bound, else None."""
    lo, hi = (float(x) for x in cfg.stages.joint.c_bounds_mm)
    for side, b in (("lower", lo), ("upper", hi)):
        if abs(c_mm / b - 1.0) <= BOUND_RTOL:
            wider = f"[{lo / 4:g}, {hi:g}]" if side == "lower" else f"[{lo:g}, {hi * 4:g}]"
            return (f"c_mm ended at the {side} bound {b:g} mm of stages.joint.c_bounds_mm [{lo:g}, {hi:g}]: the data "
                    f"do not pin it down within the bounds; widen them with stages.joint.c_bounds_mm={wider}")
    return None


def _clearance_note(problem: FitProblem, cfg: FitConfig, angle: float, a: float) -> str | None:
    """A sentence when a is below the a the fit's display was cleared for, else None."""
    a_clear, _ = clearance_parameters(cfg)
    if a >= a_clear * (1.0 - 1e-9) or problem.captured_display is None:
        return None
    return (f"a at {angle:g} deg = {a:.4g} /rad is below the a the fit's display was cleared for ({a_clear:.4g} /rad): "
            f"the lobe's tail may reach the display's edge in the fit's renders; rerun with "
            f"render.clearance_a={0.8 * a:.3g}.")


def _target_ratio_stderr(problem: FitProblem, angle: float) -> float:
    t = problem.target(angle, problem.shortest_at(angle))
    return float(t.ratio_stderr) if t.ratio_stderr is not None else 0.0


def _crb(
    data: FitData, a: float, c_mm: float, refl: dict[float, StageResult | None], problem: FitProblem
) -> tuple[float | None, str]:
    """c_mm's Cramer-Rao 1-sigma bound at the estimate, or None and why."""
    if data.dataset is None:
        return None, "no airr.data.Dataset behind these captures (made in memory): airr.fit.cramer_rao needs one"
    r0 = refl.get(0.0)
    mu = float(r0.params["mu"]) if r0 is not None else None
    if mu is None:
        return None, "no mu at 0 deg (no source capture): the bound needs the image level mu sets"
    try:
        bound = cramer_rao(data.dataset, a, c_mm, mu)
        return float(bound.sigma["c_mm"]), "airr.fit.cramer_rao at the estimate (a, c_mm, mu at 0 deg)"
    except Exception as err:  # report, do not fail the fit for its bound
        return None, f"airr.fit.cramer_rao failed: {' '.join(str(err).split())}"


def _curves(problem: FitProblem, per_angle: dict[float, StageResult], c_mm: float) -> dict[str, Any]:
    """Fit renders at the estimates, corrected, with the fit's source blur divided out."""
    items = []
    fitted_means, measured_means = [], []
    with torch.no_grad():
        pts = [(0.0, d) for d in problem.distances_mm] + [
            (t, problem.shortest_at(t)) for t in problem.angles_deg if abs(t) > 1e-9
        ]
        for angle, dist in pts:
            a = per_angle[angle].params["a"]
            # reported without the fit's source blur: the captures' MTF and the sharp edge's
            g = torch.from_numpy(blur_mtf(problem, angle))
            y = rendered_curve(problem, angle, dist, a, c_mm) / g
            t = problem.target(angle, dist)
            m = torch.from_numpy(t.mtf) / g
            sd = np.sqrt(np.clip(np.diag(t.mtf_cov), 0.0, None)) / g.numpy() if t.mtf_cov is not None else None
            items.append(
                {
                    "observation_angle_deg": angle,
                    "floating_distance_mm": dist,
                    "measured": m.tolist(),
                    "fitted": y.tolist(),
                    "measured_stderr": None if sd is None else sd.tolist(),
                    "measured_mean_mtf": float(mean_mtf(problem.frequencies, m)),
                    "fitted_mean_mtf": float(mean_mtf(problem.frequencies, y)),
                }
            )
            if abs(angle) < 1e-9:
                fitted_means.append(items[-1]["fitted_mean_mtf"])
                measured_means.append(items[-1]["measured_mean_mtf"])
    return {
        "frequencies_lpmm": problem.frequencies.tolist(),
        "items": items,
        "mean_mtf_lines": {
            "floating_distances_mm": problem.distances_mm,
            "measured": measured_means,
            "fitted": fitted_means,
        },
    }
