"""``airr-plan`` (``python -m airr.plan``): the information limit of a capture plan, and the
capture that would lower it most.

For a guess of (a, c_mm, mu), a scene and a plan of 0-degree captures (floating distances,
exposure, camera noise; the renders' spp if the captures are synthetic), it prints the
Cramer-Rao bound of :func:`airr.fit.information.cramer_rao_plan` (sigma and relative sigma
of a, c_mm, mu) and tries every candidate: one more 0-degree capture at each distance of
``candidates_mm``, or ``exposure_factor`` times the photons at each planned distance. It
ranks them by the sigma of c_mm they leave. No dataset is needed: the reduced model
synthesises the expected images. Oblique angles in ``angles_deg`` are part of the plan but
not of the bound (the reduced model holds at 0 degrees, where a and c are fitted); 0 must be
one of them.

A Hydra app; the config is ``conf/plan.yaml`` with the schema :class:`PlanConfig`
(registered as ``plan_schema``), so an unknown key or a wrong type is refused. Examples::

    python -m airr.plan                                        # the airr-synth plan
    python -m airr.plan c_mm=0.2 distances_mm=[50,250] candidates_mm=[100,150]
    python -m airr.plan spp=256 scene.resolution=64 out=plan.json

Bad input (a config typo or wrong type, no 0-degree capture, a non-positive guess, distance
or exposure) exits with status 2 and one line on stderr; other failures exit with status 1,
also one line (``AIRR_DEBUG=1`` re-raises them).
"""
from __future__ import annotations

import json
import math
import os
import time
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any, Optional

import hydra
from hydra.core.config_store import ConfigStore
from omegaconf import DictConfig, OmegaConf

from airr._cli import main_with_precheck, run_reporting_errors
from airr._resources import share_root
from airr._validate import number
from airr.data.synth import NoiseConfig
from airr.scene import SceneConfig

__all__ = ["CONF_DIR", "Candidate", "PlanConfig", "PlanError", "PlanResult", "check_plan", "main", "plan_captures"]

PROG = "airr-plan"
#: ``conf/`` of the source tree, or the installed package's copy (:func:`airr._resources.share_root`).
CONF_DIR = share_root() / "conf"


class PlanError(ValueError):
    """Bad input to airr-plan; the message names the field, its value and what is allowed."""


@dataclass
class PlanConfig:
    """The schema of ``conf/plan.yaml`` (see there for each field's meaning)."""

    a: float = 1400.0
    c_mm: float = 0.5
    mu: float = 0.85
    distances_mm: list[float] = field(default_factory=lambda: [50.0, 100.0, 150.0, 200.0, 250.0])
    angles_deg: list[float] = field(default_factory=lambda: [0.0])
    exposures: Optional[list[float]] = None
    spp: Optional[int] = None
    candidates_mm: list[float] = field(default_factory=lambda: [75.0, 125.0, 175.0, 225.0, 300.0, 400.0])
    exposure_factor: float = 2.0
    oversample: Optional[int] = None
    out: Optional[str] = None
    noise: NoiseConfig = field(default_factory=NoiseConfig)
    scene: SceneConfig = field(default_factory=SceneConfig)


ConfigStore.instance().store(name="plan_schema", node=PlanConfig)


@dataclass(frozen=True)
class Candidate:
    """One added capture and the bound it leaves.

    Attributes:
        kind: ``"distance"`` (one more 0-degree capture) or ``"exposure"`` (more photons at a
            planned distance).
        floating_distance_mm: where (mm).
        exposure: the capture's factor on ``noise.photons_at_bright`` after the change.
        sigma: the bound's sigma per parameter with the change.
        relative: sigma / value per parameter.
        sigma_c_change: relative change of sigma_c_mm against the plan (negative: smaller).
    """

    kind: str
    floating_distance_mm: float
    exposure: float
    sigma: dict[str, float]
    relative: dict[str, float]
    sigma_c_change: float

    @property
    def label(self) -> str:
        if self.kind == "distance":
            return f"+ capture at L = {self.floating_distance_mm:g} mm"
        return f"x{self.exposure:g} exposure at L = {self.floating_distance_mm:g} mm"


@dataclass(frozen=True)
class PlanResult:
    """What airr-plan found.

    Attributes:
        bound: the plan's :class:`airr.fit.CramerRaoBound`.
        candidates: every candidate, smallest sigma_c_mm first.
        seconds: wall time (s).
    """

    bound: Any
    candidates: tuple[Candidate, ...]
    seconds: float

    @property
    def best(self) -> Candidate | None:
        return self.candidates[0] if self.candidates else None

    def to_mapping(self) -> dict[str, Any]:
        b = self.bound
        return {
            "values": b.values,
            "sigma": b.sigma,
            "relative": b.relative,
            "fisher": b.fisher.tolist(),
            "covariance": b.covariance.tolist(),
            "captures": [
                {"floating_distance_mm": c.floating_distance_mm, "blur_ratio": c.blur_ratio, "fisher": c.fisher.tolist()}
                for c in b.captures
            ],
            "candidates": [{**asdict(c), "label": c.label} for c in self.candidates],
            "best": None if self.best is None else self.best.label,
            "seconds": self.seconds,
        }


def check_plan(cfg: PlanConfig) -> PlanConfig:
    """Refuses a plan the bound cannot be computed for (one :class:`PlanError` line)."""
    positive = dict(gt=0.0, error=PlanError)
    number(f"{PROG}: a", cfg.a, unit="1/rad", **positive)
    number(f"{PROG}: c_mm", cfg.c_mm, unit="mm", **positive)
    number(f"{PROG}: mu", cfg.mu, le=1.0, **positive)
    if cfg.scene.diffraction and cfg.a <= 2 * cfg.scene.k_lobes:
        raise PlanError(f"{PROG}: a={cfg.a!r} is not allowed; allowed: > 2 * scene.k_lobes = {2 * cfg.scene.k_lobes:g} (1/rad)")
    if not any(abs(float(x)) <= 1e-9 for x in cfg.angles_deg):
        raise PlanError(
            f"{PROG}: angles_deg={list(cfg.angles_deg)!r} has no 0-degree capture; allowed: a list that "
            "includes 0 (a and c are fitted, and bounded, at 0 degrees)"
        )
    if not cfg.distances_mm:
        raise PlanError(f"{PROG}: distances_mm=[] is empty; allowed: at least one floating distance (mm) for the 0-degree captures")
    for i, d in enumerate(cfg.distances_mm):
        number(f"{PROG}: distances_mm[{i}]", d, unit="mm", **positive)
    for i, d in enumerate(cfg.candidates_mm):
        number(f"{PROG}: candidates_mm[{i}]", d, unit="mm", **positive)
    if cfg.exposures is not None:
        if len(cfg.exposures) != len(cfg.distances_mm):
            raise PlanError(
                f"{PROG}: exposures={list(cfg.exposures)!r} has {len(cfg.exposures)} entries; allowed: one per "
                f"distance ({len(cfg.distances_mm)}) or null"
            )
        for i, e in enumerate(cfg.exposures):
            number(f"{PROG}: exposures[{i}]", e, **positive)
    number(f"{PROG}: exposure_factor", cfg.exposure_factor, **positive)
    if cfg.spp is not None and cfg.spp < 1:
        raise PlanError(f"{PROG}: spp={cfg.spp!r} is not allowed; allowed: null or an integer >= 1")
    try:
        cfg.noise.validate()
        for d in [*cfg.distances_mm, *cfg.candidates_mm]:
            cfg.scene.replace(floating_distance_mm=float(d), observation_angle_deg=0.0).validate()
    except ValueError as exc:
        raise PlanError(f"{PROG}: {exc}") from None
    return cfg


def plan_captures(cfg: PlanConfig | DictConfig, *, progress=None) -> PlanResult:
    """The bound of a plan and of every candidate change (see the module docstring).

    Each distance's expected image and Jacobian are computed once
    (:func:`airr.fit.information.capture_model`); a candidate only re-weights them.

    Raises:
        PlanError: bad input (:func:`check_plan`).
    """
    from airr.fit.information import CaptureNoise, bound_from_fisher, capture_model

    if isinstance(cfg, DictConfig):
        cfg = OmegaConf.to_object(cfg)
    check_plan(cfg)
    say = progress or (lambda line: None)
    t0 = time.perf_counter()
    guess = {"a": float(cfg.a), "c_mm": float(cfg.c_mm), "mu": float(cfg.mu)}
    exposures = [1.0] * len(cfg.distances_mm) if cfg.exposures is None else [float(e) for e in cfg.exposures]
    models: dict[float, Any] = {}

    def model(d: float):
        if d not in models:
            sc = cfg.scene.replace(floating_distance_mm=float(d), observation_angle_deg=0.0).validate()
            models[d] = capture_model(sc, **guess, monte_carlo=cfg.spp is not None, oversample=cfg.oversample)
            say(f"modelled the 0-degree capture at L = {d:g} mm ({time.perf_counter() - t0:.1f} s)")
        return models[d]

    def noise(e: float):
        return CaptureNoise.from_camera(cfg.noise, cfg.scene.bright_level, exposure=e, spp=cfg.spp, origin="plan")

    dists = [float(d) for d in cfg.distances_mm]
    infos = [model(d).information(noise(e)) for d, e in zip(dists, exposures)]
    total = sum((i.fisher for i in infos[1:]), infos[0].fisher.clone())
    bound = bound_from_fisher(total, guess, infos, "plan")

    candidates = []
    for d in cfg.candidates_mm:
        extra = model(float(d)).information(noise(1.0))
        b = bound_from_fisher(total + extra.fisher, guess)
        candidates.append(_candidate("distance", float(d), 1.0, b, bound))
    seen = set()
    for i, (d, e) in enumerate(zip(dists, exposures)):
        if d in seen:
            continue
        seen.add(d)
        more = model(d).information(noise(e * cfg.exposure_factor))
        b = bound_from_fisher(total - infos[i].fisher + more.fisher, guess)
        candidates.append(_candidate("exposure", d, e * cfg.exposure_factor, b, bound))
    candidates.sort(key=lambda c: c.sigma["c_mm"])
    return PlanResult(bound, tuple(candidates), time.perf_counter() - t0)


def _candidate(kind: str, d: float, e: float, b, base) -> Candidate:
    s0 = base.sigma["c_mm"]
    change = (b.sigma["c_mm"] - s0) / s0 if math.isfinite(s0) and s0 > 0 else float("nan")
    return Candidate(kind, d, e, dict(b.sigma), dict(b.relative), change)


def report(cfg: PlanConfig, result: PlanResult) -> str:
    """The printed report: the bound, per-capture blur ratios and the ranked candidates."""
    b = result.bound
    units = {"a": "1/rad", "c_mm": "mm", "mu": ""}
    lines = [
        f"{PROG}: Cramer-Rao bound at a={b.values['a']:g}, c_mm={b.values['c_mm']:g}, mu={b.values['mu']:g} from "
        f"{len(b.captures)} capture(s) at 0 deg, L = {', '.join(f'{c.floating_distance_mm:g}' for c in b.captures)} mm "
        f"({cfg.scene.resolution}^2 px; {cfg.noise.photons_at_bright:g} e- at the bright level, read noise "
        f"{cfg.noise.read_noise_e:g} e-, {cfg.noise.bits}-bit; "
        + ("no Monte Carlo noise" if cfg.spp is None else f"renders at {cfg.spp} spp") + ")",
    ]
    for n in b.names:
        line = f"  {n:<5} sigma {b.sigma[n]:.4g} {units[n]}".rstrip() + f"  ({100 * b.relative[n]:.3g} %)"
        if not b.identified(n):
            line += "  not pinned down by this plan"
        lines.append(line)
    lines.append("  c*a/(pi*R) per capture: " + ", ".join(
        f"L={c.floating_distance_mm:g}: {c.blur_ratio:.3g}" for c in b.captures))
    oblique = [x for x in cfg.angles_deg if abs(float(x)) > 1e-9]
    if oblique:
        lines.append(
            f"  (angles {', '.join(f'{float(x):g}' for x in oblique)} deg are not in the bound: the reduced model "
            "holds at 0 deg only)"
        )
    if result.candidates:
        lines.append(f"{PROG}: one added capture, smallest sigma_c_mm first:")
        for c in result.candidates:
            lines.append(
                f"  {c.label:<34} sigma_c_mm {c.sigma['c_mm']:.4g} mm ({100 * c.relative['c_mm']:.3g} %, "
                f"{100 * c.sigma_c_change:+.1f} %)  sigma_a {c.sigma['a']:.4g}  sigma_mu {c.sigma['mu']:.3g}"
            )
        best = result.best
        lines.append(
            f"{PROG}: best: {best.label}: sigma_c_mm {b.sigma['c_mm']:.4g} -> {best.sigma['c_mm']:.4g} mm "
            f"({100 * b.relative['c_mm']:.3g} % -> {100 * best.relative['c_mm']:.3g} %)"
        )
    lines.append(f"{PROG}: done in {result.seconds:.1f} s")
    return "\n".join(lines)


def run(cfg: PlanConfig | DictConfig, *, cwd: str | os.PathLike | None = None) -> PlanResult:
    """The app's job: plan, print, and write ``out`` (JSON) if set."""
    if isinstance(cfg, DictConfig):
        cfg = OmegaConf.to_object(cfg)
    result = plan_captures(cfg, progress=lambda line: print(f"{PROG}: {line}", flush=True))
    print(report(cfg, result), flush=True)
    if cfg.out:
        out = Path(cfg.out).expanduser()
        out = out if out.is_absolute() else Path(cwd or os.getcwd()) / out
        out.parent.mkdir(parents=True, exist_ok=True)
        tmp = out.with_name(out.name + ".partial")
        tmp.write_text(json.dumps(result.to_mapping(), indent=2))
        os.replace(tmp, out)
        print(f"{PROG}: wrote {out}", flush=True)
    return result


@hydra.main(version_base="1.3", config_path=str(CONF_DIR), config_name="plan")
def _app(cfg: DictConfig) -> None:
    from hydra.utils import get_original_cwd

    run_reporting_errors(PROG, lambda: run(cfg, cwd=get_original_cwd()), (PlanError,))


def main(argv: list[str] | None = None) -> None:
    """Entry point of ``airr-plan`` (``python -m airr.plan``); ``argv`` defaults to
    ``sys.argv[1:]``."""
    main_with_precheck(PROG, argv, _app, conf_dir=CONF_DIR, config_name="plan", job_name="plan", check=check_plan)


if __name__ == "__main__":
    main()
