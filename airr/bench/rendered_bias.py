"""The rendered fit's bias at a known truth, one fit setting at a time.

A fit's error on one dataset is its bias plus its noise. On captures with (almost) no noise
of their own, the error that remains is the fit's: its model against the captures' renderer.
This command measures it without running the fit: at the truth theta* it builds the fit's
problem as ``airr-fit`` does (the captures measured on the fit grid, the control-variate
correction, the render geometry and the likelihood's weights, all at theta*), takes the
whitened stage-1 residuals r(theta*) and their Jacobian J in (log a, log c_mm) by central
common-random-number differences, and reports the Gauss-Newton step from the truth,

    delta = -(J^T J)^-1 J^T r(theta*),

which is where a converged fit lands to first order (in % of a and c_mm), with the curvature's
standard errors and each distance's share of delta. ``fit_overrides`` are the fit's airr-fit
overrides (each one quoted inside the list: Hydra's grammar refuses an unquoted ``=`` there);
the same dataset is measured under each setting, so two settings compare without the
captures' noise between them.

    python -m airr.bench.rendered_bias dataset=DATASET a=1250 c_mm=0.7
    python -m airr.bench.rendered_bias dataset=DATASET a=1250 c_mm=0.7 'fit_overrides=["render.resolution=null","render.seed=2"]'
    python -m airr.bench.rendered_bias dataset=DATASET a=1250 c_mm=0.7 json=true   # one JSON line

Noise-free captures: ``airr-synth truth_file=T out=DATASET spp=2048 noise.shot_noise=false
noise.read_noise_e=0`` (and ``scene.surface_reflection=false`` without the surface ghost).
docs/fitting.md, "The rendered path's bias", has what it found.
"""
from __future__ import annotations

import json
import math
import time
import warnings
from dataclasses import asdict, dataclass, field
from typing import Sequence

import numpy as np
import torch
from omegaconf import MISSING

from airr._validate import number
from airr.bench.command import run_command

__all__ = ["BiasResult", "RenderedBiasSettings", "linearised_bias", "main"]

PROG = "python -m airr.bench.rendered_bias"

#: Step in log a and log c_mm of the central differences.
STEP = 0.01


@dataclass
class BiasResult:
    """The first-order fit offset from the truth under one set of overrides."""

    overrides: list[str]
    da_pct: float  #: where the fit lands in a, % from the truth
    dc_pct: float  #: the same for c_mm
    sigma_a_pct: float  #: the curvature's standard error of a (%)
    sigma_c_pct: float
    chi2: float  #: of the whitened residuals at the truth
    dof: int
    per_distance_pct: list[list[float]]  #: each 0-degree distance's share of (da, dc)
    seconds: float


def linearised_bias(root: str, a: float, c_mm: float, overrides: Sequence[str] = ()) -> BiasResult:
    """:class:`BiasResult` of the dataset at ``root`` at the truth (a, c_mm) (module docstring).

    Args:
        root: a dataset folder (manifest.yaml).
        a, c_mm: the truth at 0 degrees (1/rad, mm); the fit's start is set there too.
        overrides: airr-fit overrides (``key=value``), e.g. ``render.resolution=null``.
    """
    from omegaconf import OmegaConf

    import airr.data
    from airr._threads import torch_threads
    from airr.fit.core import FIT_TORCH_THREADS, typed_config
    from airr.fit.data import from_dataset
    from airr.fit.likelihood import joint_residuals_weighted, update_weights
    from airr.fit.problem import build_problem, refresh_render_geometry
    from airr.fit.rendering import update_corrections
    from airr.fit.stages import estimate_render_mu

    t0 = time.perf_counter()
    cfg = OmegaConf.merge({"retroreflector": {"a": float(a), "c_mm": float(c_mm)}},
                          OmegaConf.from_dotlist(list(overrides)))
    with warnings.catch_warnings(), torch_threads(FIT_TORCH_THREADS):
        warnings.simplefilter("ignore")
        typed = typed_config(cfg)
        problem = build_problem(from_dataset(airr.data.load_dataset(root)), typed)
        points = [(0.0, d) for d in problem.distances_mm]
        estimate_render_mu(problem, 0.0, a, c_mm, source_spp=int(typed.render.source_spp))  # as stage 1 starts
        refresh_render_geometry(problem, points, a, c_mm)
        update_corrections(problem, points, a, c_mm)
        update_weights(problem, points, a, c_mm, int(typed.fit.variance_seeds))

        def residuals(x: np.ndarray) -> np.ndarray:
            with torch.no_grad():
                return joint_residuals_weighted(problem, torch.tensor(math.exp(x[0])).float(),
                                                torch.tensor(math.exp(x[1])).float()).numpy()

        x = np.array([math.log(a), math.log(c_mm)])
        r0 = residuals(x)
        jac = np.stack([(residuals(x + STEP * e) - residuals(x - STEP * e)) / (2 * STEP) for e in np.eye(2)], axis=1)
    cov = np.linalg.inv(jac.T @ jac)
    delta = -cov @ jac.T @ r0
    k = r0.size // len(points)
    shares = [[round(float(v), 3) for v in (-cov @ jac[i * k:(i + 1) * k].T @ r0[i * k:(i + 1) * k]) * 100]
              for i in range(len(points))]
    return BiasResult(
        overrides=list(overrides), da_pct=100 * float(delta[0]), dc_pct=100 * float(delta[1]),
        sigma_a_pct=100 * math.sqrt(cov[0, 0]), sigma_c_pct=100 * math.sqrt(cov[1, 1]),
        chi2=float(r0 @ r0), dof=int(r0.size - 2), per_distance_pct=shares, seconds=time.perf_counter() - t0,
    )


@dataclass
class RenderedBiasSettings:
    """The dataset, its truth at 0 degrees, and the airr-fit overrides it is measured under."""

    dataset: str = MISSING  #: dataset folder (manifest.yaml)
    a: float = MISSING  #: the truth's a at 0 deg (1/rad)
    c_mm: float = MISSING  #: the truth's c_mm (mm)
    fit_overrides: list[str] = field(default_factory=list)  #: airr-fit overrides of this measurement (key=value each)
    json: bool = False  #: print the result as one JSON line


def check(s: RenderedBiasSettings) -> None:
    """Refuses a truth that is not positive, or overrides the fit's config refuses (ValueError)."""
    number("a", s.a, gt=0, unit="1/rad")
    number("c_mm", s.c_mm, gt=0, unit="mm")
    from omegaconf import OmegaConf

    from airr.fit.core import typed_config

    try:
        typed_config(OmegaConf.from_dotlist(list(s.fit_overrides)))
    except Exception as err:  # a malformed override, an unknown key, a wrong type
        raise ValueError(f"fit_overrides={s.fit_overrides!r}: {' '.join(str(err).split())}") from None


def main(argv: list[str] | None = None) -> int:
    """Prints the bias; ``argv`` (``key=value`` overrides) defaults to ``sys.argv[1:]``."""
    return run_command(PROG, RenderedBiasSettings, _run, argv, check=check, doc=__doc__)


def _run(args: RenderedBiasSettings) -> int:
    res = linearised_bias(args.dataset, args.a, args.c_mm, args.fit_overrides)
    if args.json:
        print(json.dumps(asdict(res)))
    else:
        print(f"rendered_bias {args.dataset} {' '.join(args.fit_overrides) or '(airr-fit defaults)'}: "
              f"a {res.da_pct:+.2f} % (sigma {res.sigma_a_pct:.2f} %), c_mm {res.dc_pct:+.2f} % "
              f"(sigma {res.sigma_c_pct:.2f} %), chi2 {res.chi2:.1f} / {res.dof} at the truth, {res.seconds:.0f} s")
        print("  per distance (da, dc) %: " + ", ".join(f"({u:+.2f}, {v:+.2f})" for u, v in res.per_distance_pct))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
