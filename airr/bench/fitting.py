"""Reduced fits for airr-bench: airr-fit's own config and stages on a dataset with known truth.

airr-bench measures how well a model setting recovers the sheet's parameters by running
``airr.fit``'s stages, configured exactly as ``airr-fit`` is (``conf/fit.yaml`` composed with
overrides, :func:`fit_config`), on a dataset whose ground truth is known. A full ``airr-fit``
(every angle) costs about a minute here, so the benchmarks run a **reduced fit**
(:func:`reduced_fit`), the same stages on fewer captures:

1. stage 1: ``a`` and ``c_mm`` jointly at 0 degrees over every 0-degree floating distance;
2. stage 2: ``a`` at each requested oblique angle (shortest distance, ``c_mm`` from stage 1);
3. stage 3: ``mu`` at 0 degrees and at each requested angle,

i.e. :func:`airr.fit.fit` itself (the one stage sequence) on the dataset with the captures at
other angles dropped, so nothing is fitted or measured there. Everything else (iterations, control-variate rounds, bounds,
optimiser, MTF path) is the composed fit config's.

The parameter error (:class:`ParamErrors`, :func:`param_errors`) of an estimate at an angle:
``a_rel = a_hat / a - 1``, ``c_rel = c_hat / c - 1`` (relative) and ``mu_abs = mu_hat - mu``
(absolute); ``param_error = max(|a_rel|, |c_rel|, |mu_abs|)`` (dimensionless). Success
(:data:`TOLERANCES`, issue 5's acceptance): |a_rel| <= 0.03, |c_rel| <= 0.05, |mu_abs| <= 0.01.
"""
from __future__ import annotations

import math
import subprocess
from dataclasses import dataclass, field
from typing import Any, Sequence

__all__ = [
    "TOLERANCES",
    "FitEstimate",
    "ParamErrors",
    "fit_config",
    "git_commit",
    "param_errors",
    "reduced_fit",
    "restrict_angles",
    "synth_config",
]

#: Issue 5's acceptance: a within 3 %, c_mm within 5 % (relative), mu within 0.01 (absolute).
TOLERANCES = {"a_rel": 0.03, "c_rel": 0.05, "mu_abs": 0.01}


def compose(config_name: str, overrides: Sequence[str] = ()) -> Any:
    """``conf/<config_name>.yaml`` composed with ``overrides`` (Hydra's compose API).

    Works inside a running Hydra app (airr-bench's own) as well as outside one: the global
    Hydra state is set aside for the composition and put back afterwards.

    Raises:
        ValueError: the overrides do not compose (the message names ``config_name`` and the
            override error, one line).
    """
    from hydra import compose as hydra_compose
    from hydra import initialize_config_dir
    from hydra.core.global_hydra import GlobalHydra

    from airr._cli import one_line
    from airr.fit.app import CONF_DIR

    gh = GlobalHydra.instance()  # initialize_config_dir puts back a deep copy of it: keep the original
    saved = gh.hydra
    gh.clear()
    try:
        with initialize_config_dir(config_dir=str(CONF_DIR), version_base="1.3", job_name="airr-bench"):
            return hydra_compose(config_name=config_name, overrides=list(overrides))
    except Exception as exc:  # Hydra's and OmegaConf's composition errors
        raise ValueError(f"airr.bench: conf/{config_name}.yaml with overrides {list(overrides)!r}: {one_line(exc)}") from None
    finally:
        GlobalHydra.set_instance(gh)
        gh.hydra = saved


def fit_config(overrides: Sequence[str] = ()) -> Any:
    """airr-fit's config (``conf/fit.yaml``) with ``overrides`` in airr-fit's own syntax
    (``render.spp=16``, ``optim.gradient=autograd``, ``++scene.k_lobes=3``); a DictConfig.

    Raises:
        ValueError: a bad override (one line).
    """
    import airr.fit.config  # noqa: F401  (registers the schema nodes)

    return compose("fit", overrides)


def synth_config(overrides: Sequence[str] = ()) -> Any:
    """airr-synth's config (``conf/synth.yaml``) with ``overrides``, as its
    :class:`airr.synth.SynthConfig` (scene, camera, fidelity of the datasets).

    Raises:
        ValueError: a bad override (one line).
    """
    from omegaconf import OmegaConf

    import airr.synth  # noqa: F401  (registers synth_schema)

    return OmegaConf.to_object(compose("synth", overrides))


def git_commit() -> str:
    """``git describe --always --dirty`` of the source tree ('unknown' outside a checkout)."""
    from airr._resources import checkout_root

    root = checkout_root()
    if root is None:
        return "unknown"
    try:
        out = subprocess.run(["git", "-C", str(root), "describe", "--always", "--dirty", "--abbrev=12"],
                             capture_output=True, text=True, timeout=10)
    except (OSError, subprocess.SubprocessError):
        return "unknown"
    return out.stdout.strip() if out.returncode == 0 and out.stdout.strip() else "unknown"


def restrict_angles(data: Any, angles_deg: Sequence[float]) -> Any:
    """The :class:`airr.fit.data.FitData` with only the captures at 0 degrees and ``angles_deg``.

    Raises:
        airr.fit.FitDataError: an angle has no capture (the message names it).
    """
    from airr.fit.data import FitData, FitDataError

    keep = {0.0, *map(float, angles_deg)}
    have = data.angles()
    missing = [t for t in keep if not any(abs(t - h) < 1e-6 for h in have)]
    if missing:
        raise FitDataError(
            f"airr.bench: {data.name} has no captures at {', '.join(f'{t:g}' for t in sorted(missing))} deg; "
            f"it has {', '.join(f'{t:g}' for t in have)}"
        )
    obs = [o for o in data.observations if any(abs(o.observation_angle_deg - t) < 1e-6 for t in keep)]
    return FitData(scene=data.scene, observations=obs, name=data.name).check()


@dataclass
class FitEstimate:
    """What a reduced fit found.

    Attributes:
        c_mm: stage 1's corner size (mm).
        a: observation angle (deg) -> a (1/rad); 0: stage 1's, others stage 2's.
        mu: observation angle (deg) -> mu (stage 3).
        seconds: wall time of the stages (s, without loading the data).
        resolution, spp: the fit's render grid (pixels per side) and samples per pixel.
        evaluations: loss evaluations of stages 1 and 2.
    """

    c_mm: float
    a: dict[float, float] = field(default_factory=dict)
    mu: dict[float, float] = field(default_factory=dict)
    seconds: float = math.nan
    resolution: int = 0
    spp: int = 0
    evaluations: int = 0
    c_mm_interval: list[float] = field(default_factory=list)  #: the fit's 90 % interval of c_mm (mm)
    c_identified: bool = False  #: the fit's verdict on c_mm (airr.fit.FitResult.c_identified)


@dataclass
class ParamErrors:
    """Errors of an estimate at one observation angle (module docstring for the definitions)."""

    a_rel: float
    c_rel: float
    mu_abs: float

    @property
    def param_error(self) -> float:
        """max(|a_rel|, |c_rel|, |mu_abs|)."""
        return max(abs(self.a_rel), abs(self.c_rel), abs(self.mu_abs))

    @property
    def success(self) -> bool:
        """Every error within :data:`TOLERANCES`."""
        return (abs(self.a_rel) <= TOLERANCES["a_rel"] and abs(self.c_rel) <= TOLERANCES["c_rel"]
                and abs(self.mu_abs) <= TOLERANCES["mu_abs"])


def param_errors(est: FitEstimate, truth: Any, angle_deg: float = 0.0) -> ParamErrors:
    """The estimate's errors at ``angle_deg`` against a :class:`airr.data.synth.GroundTruth`.

    Raises:
        KeyError: the estimate has no ``a`` or ``mu`` at that angle.
    """
    key = _angle_key(est.a, angle_deg)
    t = truth.at(angle_deg)
    return ParamErrors(a_rel=est.a[key] / t.a - 1.0, c_rel=est.c_mm / truth.c_mm - 1.0,
                       mu_abs=est.mu[_angle_key(est.mu, angle_deg)] - t.mu)


def _angle_key(d: dict[float, float], angle: float) -> float:
    for k in d:
        if abs(k - float(angle)) < 1e-6:
            return k
    raise KeyError(f"airr.bench: the fit has no estimate at {angle:g} deg; it has {sorted(d)}")


def reduced_fit(data: Any, cfg: Any, angles_deg: Sequence[float] = (), *, a0: float | None = None,
                c0_mm: float | None = None, mu0: float | None = None) -> FitEstimate:
    """The reduced fit (module docstring) of ``data`` with the composed fit config ``cfg``.

    Args:
        data: :class:`airr.fit.data.FitData` with captures at 0 degrees (two or more distances)
            and at each of ``angles_deg`` (the shortest distance), each with its source view.
        cfg: airr-fit's config (:func:`fit_config`).
        angles_deg: oblique angles to fit too (stage 2 and 3); 0 is always fitted.
        a0, c0_mm, mu0: the start; None: the config's ``retroreflector`` values.

    Raises:
        airr.fit.FitDataError: the data cannot be fitted (the message names why).
    """
    import copy

    from omegaconf import DictConfig, OmegaConf

    from airr.fit.core import fit

    oblique = [float(t) for t in angles_deg if abs(float(t)) > 1e-9]
    data = restrict_angles(data, oblique)
    cfg = copy.deepcopy(cfg) if isinstance(cfg, DictConfig) else OmegaConf.create(cfg)
    init = cfg.retroreflector
    OmegaConf.update(cfg, "retroreflector", {"a": float(init.a if a0 is None else a0),
                                             "c_mm": float(init.c_mm if c0_mm is None else c0_mm),
                                             "mu": float(init.mu if mu0 is None else mu0)}, merge=True)
    res = fit(data, cfg)
    est = FitEstimate(
        c_mm=res.c_mm,
        a={e.observation_angle_deg: e.a for e in res.angles},
        mu={e.observation_angle_deg: e.mu for e in res.angles if e.mu is not None},
        resolution=int(res.scene["resolution"]),
        spp=int(res.scene["spp"]),
        evaluations=len(res.loss_history.get("stage 1", [])) + 1
        + sum(len(v) + 1 for k, v in res.loss_history.items() if k.startswith("stage 2")),
        c_mm_interval=list(res.c_mm_interval),
        c_identified=res.c_identified,
    )
    est.seconds = float(res.timings_s["total_this_process"]) - float(res.timings_s["load"])
    return est
