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
import json
import logging
import math
import pathlib
import time
import warnings
from dataclasses import dataclass, field
from typing import Any, Callable

import numpy as np
import torch

from airr._threads import torch_threads
from airr.fit.config import FitConfig
from airr.fit.data import FitData, FitDataError, from_dataset
from airr.fit.outputs import _json_default  # results.json's one encoder of NumPy values

log = logging.getLogger("airr.fit")

__all__ = ["API", "AngleResult", "FitProgress", "FitResult", "fit", "typed_config"]

API = "airr.fit.fit()"

#: ``progress(stage, evaluation, loss)``: after every loss evaluation; ``stage`` names the
#: stage and angle ("stage 1: a, c_mm at 0 deg").
FitProgress = Callable[[str, int, float], None]


@dataclass
class AngleResult:
    """The estimates at one observation angle (``results.json``: one entry of ``angles``).

    Attributes:
        observation_angle_deg: the angle (deg).
        a: lobe parameter (1/rad); a_stderr: its standard error; a_interval: ``[lo, hi]``
            at ``fit.interval_level``.
        R_mm: path length sheet -> image centre at the shortest distance (mm);
            a_per_mm: ``a / R_mm`` (1/mm), the paper's image-plane convention.
        mu: reflectance, or None without a source view (``mu_reason`` says why);
            mu_stderr, mu_interval: its uncertainty (None with mu).
        a_identified: False when a ended within 1 % of a bound of its stage (a note names
            the bound and the override that widens it).
    """

    observation_angle_deg: float
    a: float
    mu: float | None
    a_stderr: float = math.nan
    a_interval: list[float] = field(default_factory=lambda: [math.nan, math.nan])
    mu_stderr: float | None = None
    mu_interval: list[float] | None = None
    mu_reason: str | None = None
    R_mm: float = math.nan
    a_per_mm: float = math.nan
    a_identified: bool = True


@dataclass
class FitResult:
    """Everything a fit found (``results.json`` holds exactly :meth:`to_dict`).

    Attributes:
        c_mm: corner size (mm); c_mm_stderr: its standard error (curvature);
            c_mm_interval: ``[lo, hi]`` at ``fit.interval_level`` (the profile likelihood's
            where it was computed, else the curvature's); c_mm_crb: the Cramer-Rao 1-sigma
            bound at the estimate, or None (``uncertainty["crb_note"]`` says why).
        c_identified: False when the interval's half-width exceeds
            ``fit.identified_rel_width`` of c_mm or it touches a bound or is open-ended.
        angles: one :class:`AngleResult` per observation angle (0 first).
        mu_reason: why some angle has no mu (None when every angle has one).
        notes: sentences on what the data do not pin down (also logged and on the plots).
        uncertainty: how the intervals were made: chi^2, dof, scale, covariance, profile.
        losses, loss_history, timings_s, methods, curves: as before (plots' data).
        resumed, config, dataset, scene, model: provenance.
    """

    c_mm: float
    angles: list[AngleResult]
    c_mm_stderr: float = math.nan
    c_mm_interval: list[float] = field(default_factory=lambda: [math.nan, math.nan])
    c_mm_crb: float | None = None
    c_identified: bool = False
    mu_reason: str | None = None
    notes: list[str] = field(default_factory=list)
    uncertainty: dict[str, Any] = field(default_factory=dict)
    losses: dict[str, Any] = field(default_factory=dict)
    loss_history: dict[str, list[float]] = field(default_factory=dict)
    timings_s: dict[str, Any] = field(default_factory=dict)
    methods: dict[str, Any] = field(default_factory=dict)
    curves: dict[str, Any] = field(default_factory=dict)
    resumed: bool = False
    config: dict[str, Any] = field(default_factory=dict)
    dataset: str = ""
    scene: dict[str, Any] = field(default_factory=dict)
    model: dict[str, Any] = field(default_factory=dict)
    #: the scene the fit assumed for the captures (d_rr, L's unit, camera distance, pitch, pooling)
    assumptions: dict[str, Any] = field(default_factory=dict)

    def to_dict(self) -> dict[str, Any]:
        """The JSON-ready dict of ``results.json`` (NaN written as null)."""
        return _finite(dataclasses.asdict(self))

    def to_json(self, path: str | pathlib.Path | None = None) -> str:
        """``results.json``'s text; written atomically to ``path`` when given."""
        text = json.dumps(self.to_dict(), indent=2, sort_keys=False, default=_json_default) + "\n"
        if path is not None:
            from airr.fit.checkpoint import atomic_write_text

            atomic_write_text(pathlib.Path(path), text)
        return text


def _finite(x: Any) -> Any:
    if isinstance(x, float):
        return x if math.isfinite(x) else None
    if isinstance(x, dict):
        return {k: _finite(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_finite(v) for v in x]
    if isinstance(x, np.ndarray):
        return _finite(x.tolist())
    if isinstance(x, np.generic):
        return _finite(x.item())
    return x


# ---------------------------------------------------------------------------------------------
# Config
# ---------------------------------------------------------------------------------------------


def default_config() -> Any:
    """``conf/fit.yaml`` composed with no overrides (airr-fit's defaults), a DictConfig."""
    from hydra import compose, initialize_config_dir
    from hydra.core.global_hydra import GlobalHydra

    from airr.fit.app import CONF_DIR

    gh = GlobalHydra.instance()
    saved = gh.hydra
    gh.clear()
    try:
        with initialize_config_dir(config_dir=str(CONF_DIR), version_base="1.3", job_name="airr-fit"):
            return compose(config_name="fit")
    finally:
        GlobalHydra.set_instance(gh)
        gh.hydra = saved


def merged_config(cfg: Any = None) -> Any:
    """The complete DictConfig of a fit: ``cfg`` as it is when it is a complete airr-fit config
    (``airr-fit``'s own, or :func:`airr.bench.fitting.fit_config`'s), else airr-fit's defaults
    with ``cfg`` merged on top.

    Args:
        cfg: None, a :class:`FitConfig` (its unset, i.e. MISSING, nodes keep the defaults),
            or a DictConfig/mapping of that schema.

    Raises:
        FitDataError: an unknown field or a value of the wrong type (one line naming it).
    """
    from omegaconf import DictConfig, OmegaConf

    from airr._cli import one_line

    try:
        if isinstance(cfg, DictConfig) and not OmegaConf.missing_keys(cfg) and "fit" in cfg:
            return cfg if OmegaConf.get_type(cfg) is FitConfig else OmegaConf.merge(OmegaConf.structured(FitConfig), cfg)
        base = default_config()
        if cfg is None:
            return base
        if isinstance(cfg, FitConfig):
            return OmegaConf.merge(base, OmegaConf.structured(cfg))
        if isinstance(cfg, (DictConfig, dict)):
            return OmegaConf.merge(base, cfg)
    except Exception as err:  # omegaconf's validation errors
        raise FitDataError(f"{API}: config: {one_line(err)}") from None
    raise FitDataError(f"{API}: cfg of type {type(cfg).__name__} is not a FitConfig, DictConfig or mapping.")


def typed_config(cfg: Any = None) -> FitConfig:
    """A complete, typed :class:`FitConfig` (:func:`merged_config` as dataclasses).

    Raises:
        FitDataError: an unknown field or a value of the wrong type (one line naming it).
    """
    from omegaconf import OmegaConf

    from airr._cli import one_line

    merged = merged_config(cfg)
    try:
        return OmegaConf.to_object(merged)
    except Exception as err:  # omegaconf's validation errors
        raise FitDataError(f"{API}: config: {one_line(err)}") from None


# ---------------------------------------------------------------------------------------------
# The fit
# ---------------------------------------------------------------------------------------------


def fit(
    dataset: Any,
    cfg: Any = None,
    *,
    checkpoint: Any = None,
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
        with torch_threads(FIT_TORCH_THREADS):
            return _fit(dataset, cfg, checkpoint, progress)
    except FitDataError as err:
        msg = " ".join(str(err).split())
        for prefix in ("airr-fit: ", f"{API}: "):
            if msg.startswith(prefix):
                msg = msg[len(prefix):]
        raise FitDataError(f"{API}: {msg}") from None


#: torch's intra-op threads during a fit. The fit's torch work is small (64^2 images, 20
#: frequencies) while Dr.Jit's own thread pool renders; with torch's default pool as well the
#: OpenMP threads spin against Dr.Jit's and the other processes on a shared machine (measured
#: on 2 cores at load 8: a surrogate MTF 56 ms at 2 threads, 0.5 ms at 1; a fit render's curve
#: 79 -> 38 ms of CPU). docs/benchmarks.md, "The default fit's time".
FIT_TORCH_THREADS = 1


def _check_start(cfg: FitConfig) -> None:
    init = cfg.retroreflector
    for name in ("a", "c_mm", "mu"):
        v = getattr(init, name)
        if not (isinstance(v, (int, float)) and math.isfinite(float(v)) and float(v) > 0):
            raise FitDataError(f"{API}: retroreflector.{name}={v!r} must be a finite number > 0 (the initial guess).")
    if float(init.mu) > 1:
        raise FitDataError(f"{API}: retroreflector.mu={init.mu!r} must be in (0, 1].")
    f = cfg.fit
    from airr.fit.stages import check_loss

    check_loss(str(f.loss))
    if not (0 < float(f.interval_level) < 1):
        raise FitDataError(f"{API}: fit.interval_level={f.interval_level!r} must be in (0, 1).")
    if not (float(f.identified_rel_width) > 0):
        raise FitDataError(f"{API}: fit.identified_rel_width={f.identified_rel_width!r} must be > 0.")


def _fit(dataset: Any, cfg: Any, ckpt: Any, progress: FitProgress | None) -> FitResult:
    from airr.fit.models import describe, model_records
    from airr.fit.optimiser import SolverSettings
    from airr.fit.problem import build_problem

    from omegaconf import OmegaConf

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
            correction_rounds=int(cfg.render.correction_rounds),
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


def _stages(problem: Any, data: FitData, cfg: FitConfig, solver: Any, ckpt: Any, progress: FitProgress | None) -> FitResult:
    from airr.fit.stages import StageResult, fit_angle, fit_joint, fit_reflectance, restore_state, save_state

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
    joint = cached(
        "joint", None,
        lambda: fit_joint(problem, cfg.stages.joint, solver, float(init.a), float(init.c_mm), loss=loss,
                          weight_seeds=int(opts.variance_seeds), progress=cb("stage 1: a, c_mm at 0 deg")),
        "stage 1",
    )
    a0, c_mm = joint.params["a"], joint.params["c_mm"]

    # Stage 2 -----------------------------------------------------------------------------
    per_angle: dict[float, StageResult] = {}
    a_prev = a0  # warm start: each angle from the nearest one fitted before it
    for angle in sorted(angles, key=abs):
        if abs(angle) < 1e-9:
            per_angle[angle] = StageResult(
                params={"a": a0}, loss=joint.components.get("eq6", math.nan), method="stage 1"
            )
            continue
        per_angle[angle] = r2 = cached(
            "per_angle", angle,
            lambda: fit_angle(problem, cfg.stages.per_angle, solver, angle, a_prev, c_mm, loss=loss,
                              weight_seeds=int(opts.variance_seeds), progress=cb(f"stage 2: a at {angle:g} deg")),
            f"stage 2 ({angle:g} deg)",
        )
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
                                    float(init.mu), source_spp=int(cfg.render.source_spp),
                                    progress=cb(f"stage 3: mu at {angle:g} deg")),
            f"stage 3 ({angle:g} deg)",
        )

    # Uncertainty ------------------------------------------------------------------------------
    t_unc = time.perf_counter()
    from airr.fit.report import assemble

    res = assemble(problem, data, cfg, joint, per_angle, refl)
    res.timings_s = {
        "stage1": joint.seconds,
        "stage2": {f"{t:g}": per_angle[t].seconds for t in angles},
        "stage3": {f"{t:g}": (refl[t].seconds if refl[t] is not None else None) for t in angles},
        "uncertainty": time.perf_counter() - t_unc,
    }
    return res
