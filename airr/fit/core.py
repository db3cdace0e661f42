"""The fit as a function: :func:`fit` runs the three stages on a dataset and returns a
:class:`FitResult` with an uncertainty on every parameter.

    import airr
    ds = airr.data.load_dataset("data/synthetic")
    res = airr.fit.fit(ds)                       # conf/fit.yaml's defaults
    res.c_mm, res.c_mm_interval, res.c_identified
    res.angles[0].a, res.angles[0].a_interval, res.angles[0].mu_interval
    res.to_json("results.json")                  # what airr-fit writes

``airr-fit`` (:mod:`airr.fit.app`) composes the config, calls :func:`fit` with a checkpoint
and a progress callback, and writes the outputs; ``airr-bench`` calls the same function on
its reduced datasets. The stage sequence is written here once:

1. stage 1 at 0 degrees: (a, c_mm), then their curvature and c_mm's profile
   (:mod:`airr.fit.uncertainty`);
2. stage 2 per oblique angle (nearest angle first, each from the previous a), with a's
   interval carrying c_mm's uncertainty;
3. stage 3 per angle with a source view: mu and its interval. An angle without one gets
   ``mu = None`` and :attr:`AngleResult.mu_reason`.

Conventions: ``a`` is the lobe parameter in 1/rad (sinc^2(a u), u the angular deviation);
the paper's image-plane form is ``a_per_mm = a / R_mm``, R_mm the path length from the sheet
to the image centre along the line of sight at the shortest distance,
``(d_rr + L) / cos(angle)``.
"""
from __future__ import annotations

import dataclasses
import logging
import math
import time
import warnings
from typing import Callable

from omegaconf import OmegaConf

from airr._validate import number
from airr.data import Dataset
from airr.fit.checkpoint import Checkpoint
from airr.fit.compose import API, ConfigLike, default_config, merged_config, typed_config
from airr.fit.config import FitConfig
from airr.fit.data import FitData, FitDataError, from_dataset
from airr.fit.fitproblem import FitProblem
from airr.fit.models import describe, model_records
from airr.fit.optimiser import SolverSettings
from airr.fit.problem import build_problem
from airr.fit.report import assemble
from airr.fit.result import AngleResult, FitResult
from airr.fit.stages import (
    StageResult,
    check_loss,
    estimate_render_mu,
    fit_angle,
    fit_joint,
    fit_reflectance,
    fix_oblique_camera_blur,
    restore_state,
    save_state,
)
from airr.fit.threads import FIT_TORCH_THREADS, fit_threads

log = logging.getLogger("airr.fit")

__all__ = [
    "API",
    "FIT_TORCH_THREADS",
    "AngleResult",
    "FitProgress",
    "FitResult",
    "default_config",
    "fit",
    "merged_config",
    "typed_config",
]

#: ``progress(stage, evaluation, loss)``: after every loss evaluation; ``stage`` names the
#: stage and angle ("stage 1: a, c_mm at 0 deg").
FitProgress = Callable[[str, int, float], None]


# ---------------------------------------------------------------------------------------------
# The fit
# ---------------------------------------------------------------------------------------------


def fit(
    dataset: Dataset | FitData,
    cfg: ConfigLike = None,
    *,
    checkpoint: Checkpoint | None = None,
    progress: FitProgress | None = None,
) -> FitResult:
    """Fits a, c_mm and mu to a dataset's captures (module docstring for the stages).

    Args:
        dataset: an :class:`airr.data.Dataset` (:func:`airr.data.load_dataset`) or an
            :class:`airr.fit.data.FitData`.
        cfg: :class:`FitConfig`, DictConfig or mapping of that schema; None: the defaults
            of ``conf/fit.yaml`` (what a bare ``airr-fit`` runs).
        checkpoint: an :class:`airr.fit.checkpoint.Checkpoint`: finished stages are read from
            it and each one is recorded in it as it finishes; None: no checkpoint.
        progress: called after every loss evaluation (:data:`FitProgress`).

    Returns:
        The :class:`FitResult`.

    Raises:
        FitDataError: bad input (no 0-degree captures, a non-positive initial guess, an
            unknown config field, ...): one line starting with ``airr.fit.fit():``.
    """
    try:
        with fit_threads():
            return _fit(dataset, cfg, checkpoint, progress)
    except FitDataError as err:
        msg = " ".join(str(err).split())
        for prefix in ("airr-fit: ", f"{API}: "):
            if msg.startswith(prefix):
                msg = msg[len(prefix):]
        raise FitDataError(f"{API}: {msg}") from None


def _check_start(cfg: FitConfig) -> None:
    init = cfg.retroreflector
    for name in ("a", "c_mm", "mu"):
        v = getattr(init, name)
        if not (isinstance(v, (int, float)) and math.isfinite(float(v)) and float(v) > 0):
            raise FitDataError(f"{API}: retroreflector.{name}={v!r} must be a finite number > 0 (the initial guess).")
    if float(init.mu) > 1:
        raise FitDataError(f"{API}: retroreflector.mu={init.mu!r} must be in (0, 1].")
    f = cfg.fit
    check_loss(str(f.loss))
    if not (0 < float(f.interval_level) < 1):
        raise FitDataError(f"{API}: fit.interval_level={f.interval_level!r} must be in (0, 1).")
    if not (float(f.identified_rel_width) > 0):
        raise FitDataError(f"{API}: fit.identified_rel_width={f.identified_rel_width!r} must be > 0.")
    number(f"{API}: render.correction_rounds", cfg.render.correction_rounds, ge=0, integer=True, error=FitDataError)
    number(f"{API}: render.correction_tol", cfg.render.correction_tol, gt=0, error=FitDataError)


def _fit(
    dataset: Dataset | FitData, cfg: ConfigLike, ckpt: Checkpoint | None, progress: FitProgress | None
) -> FitResult:
    t_start = time.perf_counter()
    merged = merged_config(cfg)
    resolved = OmegaConf.to_container(merged, resolve=True)
    cfg = typed_config(merged)
    _check_start(cfg)
    if isinstance(dataset, FitData):
        data = dataset.check()
    elif hasattr(dataset, "midair") and hasattr(dataset, "scene"):
        data = from_dataset(dataset)
    else:
        raise FitDataError(f"{API}: dataset of type {type(dataset).__name__} is not an airr.data.Dataset or FitData.")
    known = ckpt.get("models") if ckpt is not None else None
    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", message="Converting a tensor with requires_grad")
        problem = build_problem(data, cfg, known_models=known)
        log.info(
            "%s: %d captures; fit renders %d^2 px at %d spp (reference %d), mtf=%s, model=%s, loss=%s",
            data.name, len(data.observations), problem.scene.resolution, problem.scene.spp, problem.reference_spp,
            problem.mtf_kind, problem.model_requested, cfg.fit.loss,
        )
        for line in describe(problem.models):
            log.info("%s", line)
        if problem.model_requested == "auto" and ckpt is not None:
            if known:
                log.info("model=auto: the picks recorded in %s, not chosen again", ckpt.path)
            else:
                ckpt.put("models", model_records(problem.models))
        solver = SolverSettings(
            optim=cfg.optim, search=cfg.mtf.search, exact=problem.mtf_kind == "exact",
            correction_rounds=int(cfg.render.correction_rounds), correction_tol=float(cfg.render.correction_tol),
        )
        t_load = time.perf_counter() - t_start
        res = _stages(problem, data, cfg, solver, ckpt, progress)
    res.timings_s["load"] = t_load
    res.timings_s["total_this_process"] = time.perf_counter() - t_start
    res.resumed = bool(getattr(ckpt, "resumed", False))
    res.config = resolved
    res.dataset = data.name
    res.scene = dataclasses.asdict(problem.scene)
    res.assumptions = dict(problem.assumptions)
    res.model = {
        "requested": problem.model_requested,
        "captures": [pm.to_dict() for pm in problem.models.values()],
    }
    return res


def _stages(
    problem: FitProblem, data: FitData, cfg: FitConfig, solver: SolverSettings, ckpt: Checkpoint | None,
    progress: FitProgress | None,
) -> FitResult:
    init = cfg.retroreflector
    opts = cfg.fit
    loss = str(opts.loss)
    angles = problem.angles_deg

    def cb(label: str) -> Callable[[int, float], None] | None:
        if progress is None:
            return None
        return lambda i, value: progress(label, i, value)

    def cached(section: str, angle: float | None, run: Callable[[], StageResult], what: str) -> StageResult:
        points = [(0.0, d) for d in problem.distances_mm] if angle is None else [(angle, problem.shortest_at(angle))]
        rec = ckpt.get(section, angle) if ckpt is not None else None
        if rec is not None:
            r = StageResult.from_dict(rec)
            restore_state(problem, r.state)
            return r
        r = run()
        r.state = save_state(problem, points)
        if ckpt is not None:
            ckpt.put(section, r.to_dict(), angle)
        log.info("%s: %s loss=%.3e (%.1f s)", what, ", ".join(f"{k}={v:.5g}" for k, v in r.params.items()), r.loss, r.seconds)
        return r

    # Stage 1 -----------------------------------------------------------------------------
    source_spp = int(cfg.render.source_spp)

    def joint_run() -> StageResult:
        estimate_render_mu(problem, 0.0, float(init.a), float(init.c_mm), source_spp=source_spp)
        return fit_joint(problem, cfg.stages.joint, solver, float(init.a), float(init.c_mm), loss=loss,
                         weight_seeds=int(opts.variance_seeds), progress=cb("stage 1: a, c_mm at 0 deg"))

    joint = cached("joint", None, joint_run, "stage 1")
    a0, c_mm = joint.params["a"], joint.params["c_mm"]
    fix_oblique_camera_blur(problem, a0, c_mm)

    # Stage 2 -----------------------------------------------------------------------------
    per_angle: dict[float, StageResult] = {}
    a_prev = a0  # warm start: each angle from the nearest one fitted before it
    for angle in sorted(angles, key=abs):
        if abs(angle) < 1e-9:
            per_angle[angle] = StageResult(
                params={"a": a0}, loss=joint.components.get("eq6", math.nan), method="stage 1"
            )
            continue
        def angle_run() -> StageResult:
            estimate_render_mu(problem, angle, a_prev, c_mm, source_spp=source_spp)
            return fit_angle(problem, cfg.stages.per_angle, solver, angle, a_prev, c_mm, loss=loss,
                             weight_seeds=int(opts.variance_seeds), progress=cb(f"stage 2: a at {angle:g} deg"))

        per_angle[angle] = r2 = cached("per_angle", angle, angle_run, f"stage 2 ({angle:g} deg)")
        a_prev = r2.params["a"]

    # Stage 3 -----------------------------------------------------------------------------
    refl: dict[float, StageResult | None] = {}
    for angle in angles:
        if not data.has_source(angle):
            refl[angle] = None
            continue
        refl[angle] = cached(
            "reflectance", angle,
            lambda: fit_reflectance(problem, cfg.stages.reflectance, angle, per_angle[angle].params["a"], c_mm,
                                    float(init.mu), source_spp=source_spp,
                                    progress=cb(f"stage 3: mu at {angle:g} deg")),
            f"stage 3 ({angle:g} deg)",
        )

    # Uncertainty ------------------------------------------------------------------------------
    t_unc = time.perf_counter()
    res = assemble(problem, data, cfg, joint, per_angle, refl)
    res.timings_s = {
        "stage1": joint.seconds,
        "stage2": {f"{t:g}": per_angle[t].seconds for t in angles},
        "stage3": {f"{t:g}": (refl[t].seconds if refl[t] is not None else None) for t in angles},
        "uncertainty": time.perf_counter() - t_unc,
    }
    return res
