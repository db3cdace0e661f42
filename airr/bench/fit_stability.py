"""Stability of the fit itself: success rate of airr-fit's stages on synthetic datasets.

Unlike :mod:`airr.bench.stability` (a 1-D study of Eq. 6 with the analytic model), this runs
airr-fit's own stages, configured by ``conf/fit.yaml`` (:func:`airr.bench.fitting.fit_config`),
on datasets rendered by airr-synth's library (:func:`airr.data.synth.synthesize`, with the
scene, camera and fidelity of ``conf/synth.yaml``) from a chosen truth. To fit its budget each
fit is the **reduced fit** of :func:`airr.bench.fitting.reduced_fit` at 0 degrees only:
stage 1 (a and c_mm jointly over the dataset's floating distances) then stage 3 (mu); the
datasets hold 0-degree captures at ``distances_mm`` (default 50, 150, 250 mm) and the source
view. Everything else is airr-fit's default (iterations, control-variate rounds, optimiser
and ``optim.gradient``), plus ``fit_overrides``.

Success (:data:`airr.bench.fitting.TOLERANCES`, the acceptance tolerances): |a_hat/a - 1| <= 3 %,
|c_hat/c - 1| <= 5 % and |mu_hat - mu| <= 0.01, all three. A fit that raises (e.g. no usable
edge) is a failure, with the reason in ``note``.

Four studies around one base cell (the base truth ``a``, ``c_mm``, ``mu``; airr-fit's default
start, the ``retroreflector`` config, as ratios to the base truth: 1000/1400 and 0.4/0.5 for
the defaults; the fit config's ``render.spp``; conf/synth.yaml's camera), each varying one thing:

* ``init``: the start, ``a0 = f a`` with ``c0 = f c`` (``same``: the two blurs partly cancel
  in the MTF) or ``c0 = c / f`` (``opposite``: both blur more, or both less), for ``f`` in
  ``init_factors`` (``f = 1``: the truth, once);
* ``spp``: the fit's ``render.spp`` (its 1024-spp control variate stays);
* ``noise``: the camera's ``noise.photons_at_bright`` (shot noise; relative noise at the
  bright level ``sqrt(N + read^2) / N``, column ``noise_rel``);
* ``c``: the truth's ``c_mm`` against the diffraction blur ``pi R / a`` at the shortest
  distance (R = d_rr + L; the first zero of the sinc² lobe at the image plane), started from
  the default start's ratios.

Each cell is repeated for ``seeds`` replicates: replicate ``s`` renders its dataset with
airr-synth seed ``s`` and fits with ``render.seed = 1 + s``. Cells shared between studies
(the base cell) are fitted once and reported in each.
"""
from __future__ import annotations

import math
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable

__all__ = ["FIT_STABILITY_COLUMNS", "FitStabilityConfig", "run_fit_stability"]

FIT_STABILITY_COLUMNS = (
    "study", "x", "init_direction", "seed", "a0", "c0_mm", "spp", "photons_at_bright", "noise_rel",
    "c_over_blur", "blur_mm", "a_true", "a_hat", "a_rel", "c_true_mm", "c_hat_mm", "c_rel", "mu_true", "mu_hat",
    "mu_abs", "param_error", "success", "fit_seconds", "evaluations", "optim_gradient", "commit", "note",
)


@dataclass
class FitStabilityConfig:
    """``bench.fit_stability`` (``conf/bench/stability.yaml``); the module docstring says what each does."""

    enabled: bool = False
    a: float = 1400.0  #: base truth at 0 degrees (the bundled dataset's)
    c_mm: float = 0.5
    mu: float = 0.85
    distances_mm: list[float] = field(default_factory=lambda: [50.0, 150.0, 250.0])
    synth_spp: int = 256  #: spp of the datasets' renders
    synth_overrides: list[str] = field(default_factory=list)  #: more airr-synth overrides (conf/synth.yaml)
    fit_overrides: list[str] = field(default_factory=list)  #: more airr-fit overrides (conf/fit.yaml)
    seeds: int = 3  #: replicates per cell
    studies: list[str] = field(default_factory=lambda: ["init", "spp", "noise", "c"])
    init_factors: list[float] = field(default_factory=lambda: [0.5, 0.7, 1.0, 1.4, 2.0])
    init_directions: list[str] = field(default_factory=lambda: ["same", "opposite"])
    spps: list[int] = field(default_factory=lambda: [8, 32, 128])
    photons_at_bright: list[float] = field(default_factory=lambda: [20000.0, 2500.0, 500.0])
    c_values_mm: list[float] = field(default_factory=lambda: [0.1, 0.2, 0.35, 0.5, 0.8])


STUDIES = ("init", "spp", "noise", "c")


def check_config(cfg: FitStabilityConfig) -> None:
    """Raises ValueError naming a bad field."""
    api = "airr.bench.fit_stability"
    bad = [s for s in cfg.studies if s not in STUDIES]
    if bad or not cfg.studies:
        raise ValueError(f"{api}: studies={list(cfg.studies)!r}; allowed: a non-empty list of {', '.join(STUDIES)}")
    bad = [d for d in cfg.init_directions if d not in ("same", "opposite")]
    if bad:
        raise ValueError(f"{api}: init_directions={list(cfg.init_directions)!r}; allowed: same, opposite")
    if cfg.seeds < 1:
        raise ValueError(f"{api}: seeds={cfg.seeds!r} must be >= 1")
    for name in ("init_factors", "spps", "photons_at_bright", "c_values_mm", "distances_mm"):
        vals = list(getattr(cfg, name))
        if not vals or any(not (isinstance(v, (int, float)) and v > 0) for v in vals):
            raise ValueError(f"{api}: {name}={vals!r} must be a non-empty list of positive numbers")
    if len(cfg.distances_mm) < 2:
        raise ValueError(f"{api}: distances_mm={list(cfg.distances_mm)!r}; stage 1 needs two or more")


@dataclass(frozen=True)
class _Cell:
    c_mm: float
    photons: float | None  # None: conf/synth.yaml's
    spp: int | None  # None: the fit config's
    a0_ratio: float
    c0_ratio: float


def _cells(cfg: FitStabilityConfig, a_ratio: float, c_ratio: float) -> list[tuple[str, float, str, _Cell]]:
    """(study, x, init_direction, cell) for every point of the requested studies."""
    out: list[tuple[str, float, str, _Cell]] = []
    if "init" in cfg.studies:
        for f in cfg.init_factors:
            dirs = ["truth"] if abs(f - 1.0) < 1e-12 else list(cfg.init_directions)
            for d in dirs:
                out.append(("init", float(f), d, _Cell(cfg.c_mm, None, None, float(f),
                                                       float(f) if d in ("same", "truth") else 1.0 / float(f))))
    if "spp" in cfg.studies:
        out += [("spp", float(s), "default", _Cell(cfg.c_mm, None, int(s), a_ratio, c_ratio)) for s in cfg.spps]
    if "noise" in cfg.studies:
        out += [("noise", float(p), "default", _Cell(cfg.c_mm, float(p), None, a_ratio, c_ratio))
                for p in cfg.photons_at_bright]
    if "c" in cfg.studies:
        out += [("c", float(c), "default", _Cell(float(c), None, None, a_ratio, c_ratio)) for c in cfg.c_values_mm]
    return out


def run_fit_stability(cfg: FitStabilityConfig, progress: Callable[[str], None] = print) -> list[dict]:
    """Runs the studies; returns rows of :data:`FIT_STABILITY_COLUMNS` (one per cell and seed).

    Raises:
        ValueError: a bad field or override (one line).
    """
    from airr.bench.fitting import fit_config, git_commit, param_errors, reduced_fit, synth_config
    from airr.data.synth import AngleTruth, GroundTruth, synthesize
    from airr.fit.data import FitDataError, load_fit_data

    check_config(cfg)
    base_fit = fit_config(list(cfg.fit_overrides))
    a_ratio = float(base_fit.retroreflector.a) / cfg.a
    c_ratio = float(base_fit.retroreflector.c_mm) / cfg.c_mm
    mu0 = float(base_fit.retroreflector.mu)
    default_spp = int(base_fit.render.spp)
    gradient = str(base_fit.optim.get("gradient", ""))
    commit = git_commit()
    cells = _cells(cfg, a_ratio, c_ratio)
    datasets: dict[tuple, object] = {}
    fits: dict[tuple, dict] = {}
    rows: list[dict] = []
    t_start = time.perf_counter()
    with tempfile.TemporaryDirectory(prefix="airr-bench-fit-stability-") as tmp:

        def dataset(c_mm: float, photons: float | None, seed: int):
            key = (c_mm, photons, seed)
            if key not in datasets:
                ov = [f"seed={seed}", f"spp={cfg.synth_spp}", "angles_deg=[0]",
                      f"distances_mm=[{','.join(f'{d:g}' for d in cfg.distances_mm)}]", *cfg.synth_overrides]
                if photons is not None:
                    ov.append(f"noise.photons_at_bright={photons:g}")
                scfg = synth_config(ov)
                truth = GroundTruth(c_mm=c_mm, angles=(AngleTruth(0.0, cfg.a, cfg.mu),))
                out = Path(tmp) / f"ds{len(datasets)}"
                synthesize(truth, scfg.scene, list(scfg.distances_mm), list(scfg.angles_deg), out, spp=scfg.spp,
                           texture_resolution=scfg.texture_resolution, noise=scfg.noise, seed=scfg.seed,
                           layout=scfg.layout)
                scene0 = scfg.scene.replace(floating_distance_mm=min(scfg.distances_mm))
                n = float(scfg.noise.photons_at_bright)
                datasets[key] = (load_fit_data(out), truth, math.sqrt(n + scfg.noise.read_noise_e ** 2) / n,
                                 math.pi * scene0.path_length_mm / cfg.a, n)
            return datasets[key]

        for k, (study, x, direction, cell) in enumerate(cells):
            for seed in range(cfg.seeds):
                data, truth, noise_rel, blur, photons = dataset(cell.c_mm, cell.photons, seed)
                spp = default_spp if cell.spp is None else cell.spp
                a0, c0 = cell.a0_ratio * cfg.a, cell.c0_ratio * cell.c_mm
                key = (cell.c_mm, photons, seed, spp, round(a0, 6), round(c0, 9))
                row = {"study": study, "x": x, "init_direction": direction, "seed": seed, "a0": a0, "c0_mm": c0,
                       "spp": spp, "photons_at_bright": photons, "noise_rel": noise_rel,
                       "c_over_blur": cell.c_mm / blur, "blur_mm": blur, "a_true": cfg.a, "c_true_mm": cell.c_mm,
                       "mu_true": cfg.mu, "optim_gradient": gradient, "commit": commit}
                if key not in fits:
                    fcfg = fit_config([*cfg.fit_overrides, f"render.spp={spp}", f"render.seed={1 + seed}"])
                    try:
                        est = reduced_fit(data, fcfg, a0=a0, c0_mm=c0, mu0=mu0)
                        err = param_errors(est, truth, 0.0)
                        fits[key] = {"a_hat": est.a[0.0], "a_rel": err.a_rel, "c_hat_mm": est.c_mm, "c_rel": err.c_rel,
                                     "mu_hat": est.mu[0.0], "mu_abs": err.mu_abs, "param_error": err.param_error,
                                     "success": err.success, "fit_seconds": est.seconds,
                                     "evaluations": est.evaluations, "note": ""}
                    except FitDataError as exc:
                        fits[key] = {"success": False, "note": f"fit failed: {' '.join(str(exc).split())}"}
                    f = fits[key]
                    progress(f"fit stability [{k + 1}/{len(cells)}] {study} x={x:g} {direction} seed {seed}: "
                             + (f"a {f['a_rel']:+.4f} c {f['c_rel']:+.4f} mu {f['mu_abs']:+.4f} "
                                f"{'ok' if f['success'] else 'FAIL'} ({f['fit_seconds']:.1f} s)" if "a_rel" in f
                                else f["note"])
                            + f" [{time.perf_counter() - t_start:.0f} s]")
                rows.append({**row, **fits[key]})
    return rows
