"""``airr-bench`` (``python -m airr.bench``): the speed/accuracy benchmark of the model settings.

A Hydra app over :func:`run`; the config is ``conf/bench.yaml`` with the schema
:class:`BenchConfig` (registered as ``bench_schema``), the sweep in the group ``bench``
(``bench=quick``, the default, a handful of settings in well under two minutes, run in CI by
``tests/bench``; ``bench=full``, the documented sweep whose files are committed in
``data/benchmarks``; ``bench=stability``, only the stability study of the fit itself;
``bench=coverage``, the coverage study as a multirun, one job per truth and seed, and
``bench=coverage_summary``, its summary; :mod:`airr.bench.coverage`) and the
model whose per-scene pick is recorded in the group ``model`` (default ``model=auto``). Examples::

    python -m airr.bench                                  # quick, into outputs/bench-quick
    OMP_WAIT_POLICY=PASSIVE python -m airr.bench bench=full out=data/benchmarks   # the committed files
    OMP_WAIT_POLICY=PASSIVE python -m airr.bench bench=stability out=data/benchmarks   # the fit's stability
    python -m airr.bench bench=quick out=/tmp/b bench.spps=[16]
    python -m airr.bench bench=quick bench.resolutions=[64] bench.param_error.enabled=true
    python -m airr.bench bench=full out=data/benchmarks charts_only=true   # redraw from the CSVs
    python -m airr.bench bench=coverage out=outputs/coverage    # 18 jobs (6 truths x 3 seeds)
    python -m airr.bench bench=coverage out=outputs/coverage hydra/launcher=slurm   # on a cluster
    python -m airr.bench bench=coverage_summary out=outputs/coverage   # bias, RMS/CRB, coverage, chart

For every scene and resolution it measures a reference (:func:`airr.model.measure_reference`,
per MTF method), then every setting (each rendered variant at each spp, the analytic model
once, where valid) with :func:`airr.bench.sweep.measure_setting`, and writes

* ``{prefix}_sweep.csv`` (columns :data:`airr.bench.sweep.COLUMNS`) and
  ``{prefix}_time_vs_error.png`` (log-log, Pareto front marked and labelled);
* with ``bench.param_error.enabled``: the ``param_error`` column, from a reduced airr-fit of
  each rendered setting on a dataset with known truth (:mod:`airr.bench.param_error`), and
  ``{prefix}_param_error.csv`` with one row per fit and angle;
* ``{prefix}_auto.csv``: what the ``model`` config resolves to per scene (``model=auto``:
  :func:`airr.model.select_model`'s pick, error and reason);
* with ``bench.stability.enabled``: ``{prefix}_stability_init.csv``, ``{prefix}_stability_c.csv``
  and ``{prefix}_stability.png`` (:mod:`airr.bench.stability`, a 1-D study of Eq. 6);
* with ``bench.fit_stability.enabled``: ``{prefix}_fits.csv`` and ``{prefix}_fits.png``
  (:mod:`airr.bench.fit_stability`: success rate of airr-fit's stages against the start, spp,
  camera noise and c / blur); ``bench.sweep=false`` skips the sweep and the pick;
* ``{prefix}_command.txt``: the command line that made them (and, where fits ran, the commit
  and airr-fit's default ``optim.gradient``).

Bad input (a config typo or wrong type, an unknown MTF method, a bad scene or setting) exits
with status 2 and one line on stderr; other failures with status 1, also one line
(``AIRR_DEBUG=1`` re-raises them). The config and error handling follow ``airr.synth``.
"""
from __future__ import annotations

import os
import shlex
import time
from dataclasses import dataclass, field
from pathlib import Path

import hydra
from hydra.core.config_store import ConfigStore
from omegaconf import DictConfig, OmegaConf

from airr.bench.coverage import CoverageConfig
from airr.fit.config import ModelConfig  # also registers conf/model's schema, model/model_schema
from airr.bench.fit_stability import FitStabilityConfig
from airr.bench.param_error import ParamErrorConfig
from airr.bench.stability import StabilityConfig
from airr.model import ModelSetting
from airr.model.select import MTF_METHODS
from airr._cli import main_with_precheck, run_reporting_errors
from airr.synth import CONF_DIR

__all__ = ["BenchConfig", "BenchError", "SceneCase", "SweepConfig", "main", "run"]

PROG = "airr-bench"


@dataclass
class SceneCase:
    """One benchmark scene: the geometry that differs from SceneConfig's defaults and the
    sheet's parameters to image it with."""

    name: str = "normal"
    floating_distance_mm: float = 100.0
    observation_angle_deg: float = 0.0
    retroreflector_distance_mm: float = 150.0
    a: float = 600.0
    c_mm: float = 0.3
    mu: float = 0.8


@dataclass
class SweepConfig:
    """The sweep (``conf/bench/*.yaml``): scenes x resolutions x (variants x spps + analytic)
    x MTF methods."""

    mode: str = "quick"
    sweep: bool = True  #: the model-settings sweep and the model's pick (false: only the studies below)
    scenes: list[SceneCase] = field(default_factory=lambda: [SceneCase()])
    resolutions: list[int] = field(default_factory=lambda: [48])
    spps: list[int] = field(default_factory=lambda: [16, 64])
    #: rendered variants; each is run at every spp (its own spp is ignored) and resolution
    variants: list[ModelSetting] = field(default_factory=lambda: [ModelSetting()])
    analytic: bool = True  #: also the analytic model (scenes at 0 deg only)
    mtf_methods: list[str] = field(default_factory=lambda: ["exact", "surrogate"])
    reference_spp: int = 256
    reference_k_lobes: float = 20.0
    repeats: int = 1  #: timed calls per measurement (median)
    gradient: bool = False  #: also time a gradient pass
    f_max: float = 1.0  #: band of the MTF error (lp/mm)
    stability: StabilityConfig = field(default_factory=lambda: StabilityConfig(enabled=False))
    #: the param_error column: a reduced airr-fit per rendered setting (airr.bench.param_error)
    param_error: ParamErrorConfig = field(default_factory=ParamErrorConfig)
    #: the stability of the fit itself (airr.bench.fit_stability)
    fit_stability: FitStabilityConfig = field(default_factory=FitStabilityConfig)
    #: the coverage study: one job per truth and seed, and its summary (airr.bench.coverage)
    coverage: CoverageConfig = field(default_factory=CoverageConfig)


@dataclass
class BenchConfig:
    """The schema of ``conf/bench.yaml``."""

    out: str = "outputs/bench-quick"  #: output folder (relative: to the start directory)
    prefix: str = ""  #: file name prefix ("" : the sweep's mode)
    bench: SweepConfig = field(default_factory=SweepConfig)
    #: conf/model's schema (the fit's: ModelSetting less spp and resolution, which the sweep sets)
    model: ModelConfig = field(default_factory=lambda: ModelConfig(kind="auto"))
    auto_resolution: int = 64  #: resolution at which the model's pick is resolved per scene
    charts_only: bool = False  #: redraw the PNGs from the CSVs already in ``out`` (no measuring)


ConfigStore.instance().store(name="bench_schema", node=BenchConfig)


def model_setting(cfg: BenchConfig) -> ModelSetting:
    """The :class:`~airr.model.ModelSetting` of ``cfg.model`` (conf/model; spp and resolution
    are ModelSetting's defaults: the pick is resolved at ``auto_resolution``)."""
    import dataclasses

    return ModelSetting(**dataclasses.asdict(cfg.model))


class BenchError(ValueError):
    """Bad input to :func:`run`; the message names it."""


def _scene(case: SceneCase, resolution: int):
    from airr.scene import SceneConfig

    return SceneConfig(
        floating_distance_mm=case.floating_distance_mm,
        observation_angle_deg=case.observation_angle_deg,
        retroreflector_distance_mm=case.retroreflector_distance_mm,
        resolution=resolution,
    )


def _check(cfg: BenchConfig) -> None:
    sw = cfg.bench
    bad = [m for m in sw.mtf_methods if m not in MTF_METHODS]
    if bad or not sw.mtf_methods:
        raise BenchError(f"{PROG}: bench.mtf_methods={list(sw.mtf_methods)!r}; allowed: a non-empty list of {', '.join(MTF_METHODS)}")
    if sw.fit_stability.enabled:
        from airr.bench.fit_stability import check_config

        try:
            check_config(sw.fit_stability)
        except ValueError as exc:
            raise BenchError(f"{PROG}: bench.fit_stability: {exc}") from None
    if sw.coverage.enabled or sw.coverage.summary:
        from airr.bench.coverage import check_coverage

        try:
            check_coverage(sw.coverage)
        except ValueError as exc:
            raise BenchError(f"{PROG}: {exc}") from None
    if not sw.sweep:
        if not (sw.stability.enabled or sw.fit_stability.enabled or sw.coverage.enabled or sw.coverage.summary):
            raise BenchError(f"{PROG}: bench.sweep=false with no study enabled (bench.stability, bench.fit_stability, "
                             "bench.coverage): nothing to do")
        return
    if not sw.scenes or not sw.resolutions or (not sw.spps and sw.variants):
        raise BenchError(f"{PROG}: bench.scenes, bench.resolutions and bench.spps must not be empty")
    for v in sw.variants:
        if v.kind != "rendered":
            raise BenchError(f"{PROG}: bench.variants holds kind={v.kind!r}; variants are rendered (use bench.analytic)")
    pe = sw.param_error
    if pe.enabled:
        bad = [m for m in pe.mtf_methods if m not in MTF_METHODS]
        if bad or not pe.mtf_methods:
            raise BenchError(f"{PROG}: bench.param_error.mtf_methods={list(pe.mtf_methods)!r}; allowed: a non-empty list of {', '.join(MTF_METHODS)}")
        if pe.variants not in ("first", "all"):
            raise BenchError(f"{PROG}: bench.param_error.variants={pe.variants!r}; allowed: 'first', 'all'")
        from airr.bench.fitting import fit_config

        try:
            fit_config(list(pe.fit_overrides))
        except ValueError as exc:
            raise BenchError(f"{PROG}: bench.param_error.fit_overrides: {exc}") from None
    try:
        for case in sw.scenes:
            for r in sw.resolutions:
                _scene(case, r).validate()
        for v in sw.variants:
            v.validate()
        model_setting(cfg).validate()
    except ValueError as exc:
        raise BenchError(f"{PROG}: {exc}") from None


def run(cfg: BenchConfig | DictConfig, *, cwd: str | os.PathLike | None = None, command: str | None = None,
        progress=print) -> dict[str, Path]:
    """Runs the benchmark on a composed config; returns the files written (name -> path).

    Raises:
        BenchError: bad input (nothing written).
    """
    from airr.bench.charts import plot_fit_stability, plot_stability, write_csv

    if isinstance(cfg, DictConfig):
        cfg = OmegaConf.to_object(cfg)
    _check(cfg)
    sw = cfg.bench
    out = Path(cfg.out).expanduser()
    out = out if out.is_absolute() else Path(cwd or os.getcwd()) / out
    prefix = cfg.prefix or sw.mode
    if cfg.charts_only:
        return _redraw(out, prefix, sw, progress)
    if os.environ.get("OMP_WAIT_POLICY", "").upper() != "PASSIVE":
        progress(f"{PROG}: note: OMP_WAIT_POLICY is not PASSIVE; on a busy machine torch's OpenMP threads "
                 "spin-wait and the analytic model's times grow 10-20x (measured)")
    t_start = time.perf_counter()
    lines = [command or "python -m airr.bench (called from Python)"]
    if sw.fit_stability.enabled or (sw.sweep and sw.param_error.enabled):  # the source the fits ran, at the start
        from airr.bench.fitting import fit_config, git_commit

        gradient = fit_config().optim.get("gradient", "n/a")
        lines.append(f"# fits measured at commit {git_commit()} with airr-fit's default optim.gradient={gradient}")
    files: dict[str, Path] = _sweep(cfg, out, prefix, progress) if sw.sweep else {}
    titles = _titles(sw)
    if sw.stability.enabled:
        from airr.bench.stability import C_COLUMNS, INIT_COLUMNS, run_stability

        init_rows, c_rows = run_stability(sw.stability, progress=lambda s: progress(f"{PROG}: {s}"))
        files["stability_init_csv"] = write_csv(out / f"{prefix}_stability_init.csv", init_rows, INIT_COLUMNS)
        files["stability_c_csv"] = write_csv(out / f"{prefix}_stability_c.csv", c_rows, C_COLUMNS)
        files["stability_png"] = plot_stability(init_rows, c_rows, out / f"{prefix}_stability.png", title=titles[1])
    if sw.fit_stability.enabled:
        from airr.bench.fit_stability import FIT_STABILITY_COLUMNS, run_fit_stability
        from airr.fit.data import FitDataError

        try:
            fit_rows = run_fit_stability(sw.fit_stability, progress=lambda s: progress(f"{PROG}: {s}"))
        except (FitDataError, ValueError) as exc:
            raise BenchError(f"{PROG}: bench.fit_stability: {' '.join(str(exc).split())}") from None
        files["fit_stability_csv"] = write_csv(out / f"{prefix}_fits.csv", fit_rows, FIT_STABILITY_COLUMNS)
        files["fit_stability_png"] = plot_fit_stability(fit_rows, out / f"{prefix}_fits.png",
                                                        title=_fit_stability_title(sw, fit_rows))
    if sw.coverage.enabled:
        from airr.bench.coverage import run_coverage_job

        try:
            _, files["coverage_row_csv"] = run_coverage_job(sw.coverage, out, progress=lambda s: progress(f"{PROG}: {s}"))
        except ValueError as exc:
            raise BenchError(f"{PROG}: {' '.join(str(exc).split())}") from None
    if sw.coverage.summary:
        from airr.bench.coverage import write_summary

        try:
            files.update(write_summary(out, progress=lambda s: progress(f"{PROG}: {s}")))
        except ValueError as exc:
            raise BenchError(f"{PROG}: {' '.join(str(exc).split())}") from None
    cmd = out / (f"{prefix}_t{sw.coverage.truth}_s{sw.coverage.seed}_command.txt" if sw.coverage.enabled
                 else f"{prefix}_command.txt")
    cmd.write_text("\n".join(lines) + "\n")
    files["command_txt"] = cmd
    progress(f"{PROG}: wrote {len(files)} files to {out} in {time.perf_counter() - t_start:.1f} s")
    return files


def _sweep(cfg: BenchConfig, out: Path, prefix: str, progress) -> dict[str, Path]:
    """The model-settings sweep (with its param_error fits) and the model config's pick per scene."""
    from airr.bench.charts import plot_time_vs_error, write_csv
    from airr.bench.sweep import COLUMNS, measure_setting
    from airr.model import measure_references, reference_setting, resolve_setting

    sw = cfg.bench
    rows: list[dict] = []
    fitted: dict[str, tuple[ModelSetting, int]] = {}  # the param_error fits: (setting, resolution)
    for case in sw.scenes:
        for res in sw.resolutions:
            scene = _scene(case, res)
            ref_setting = reference_setting(scene, spp=sw.reference_spp, k_lobes=sw.reference_k_lobes)
            refs = measure_references(scene, case.a, case.c_mm, case.mu, setting=ref_setting, f_max=sw.f_max,
                                      methods=list(sw.mtf_methods))
            progress(f"{PROG}: {case.name} {res}px: reference {ref_setting.name()} "
                     f"(noise floor {refs[sw.mtf_methods[0]].noise_floor:.4f})")
            settings = [v.replace(spp=spp) for v in sw.variants for spp in sw.spps]
            if sw.analytic:
                settings.insert(0, ModelSetting(kind="analytic"))
            for s in settings:
                if s.why_invalid(scene) is not None:
                    continue  # the analytic model off 0 deg: never run, never on the chart
                new = measure_setting(s, scene, case.a, case.c_mm, case.mu, refs, scene_name=case.name,
                                      repeats=sw.repeats, gradient=sw.gradient, f_max=sw.f_max)
                rows.extend(new)
                if sw.param_error.enabled and _to_fit(sw, s):
                    fitted.setdefault(f"{s.name()} {res}", (s, res))
                progress(f"{PROG}:   {s.name():34s} {new[0]['wall_time_s']:7.3f} s  error "
                         + " ".join(f"{r['mtf_method']} {r['mtf_error']:.4f}" for r in new) + (f" ({new[0]['note']})" if new[0]["note"] else ""))
    files: dict[str, Path] = {}
    if sw.param_error.enabled:
        files["param_error_csv"] = _param_error(sw.param_error, rows, list(fitted.values()),
                                                out / f"{prefix}_param_error.csv", progress)
    files["sweep_csv"] = write_csv(out / f"{prefix}_sweep.csv", rows, COLUMNS)
    files["time_vs_error_png"] = plot_time_vs_error(rows, out / f"{prefix}_time_vs_error.png", title=_titles(sw)[0])
    # --- the model config's pick per scene ------------------------------------------------
    auto_rows = []
    for case in sw.scenes:
        scene = _scene(case, cfg.auto_resolution)
        picked, choice = resolve_setting(model_setting(cfg), scene, case.a, case.c_mm, case.mu)
        auto_rows.append({
            "scene": case.name, "observation_angle_deg": case.observation_angle_deg,
            "floating_distance_mm": case.floating_distance_mm, "resolution": cfg.auto_resolution,
            "model": model_setting(cfg).name(), "picked": picked.name(),
            "mtf_error": choice.mtf_error if choice else float("nan"),
            "tolerance": choice.effective_tolerance if choice else float("nan"),
            "reason": choice.reason if choice else "the model config names a setting; nothing to pick",
        })
        progress(f"{PROG}: {model_setting(cfg).name()} on {case.name}: {auto_rows[-1]['reason']}")
    files["auto_csv"] = write_csv(out / f"{prefix}_auto.csv", auto_rows, list(auto_rows[0]))
    return files


def _to_fit(sw: SweepConfig, s: ModelSetting) -> bool:
    """Whether the param_error fits include setting ``s`` of the sweep."""
    from airr.bench.param_error import fittable

    if not fittable(s):
        return False
    return s.kind == "analytic" or sw.param_error.variants == "all" or s == sw.variants[0].replace(spp=s.spp)


def _param_error(cfg: ParamErrorConfig, rows: list[dict], settings: list[tuple[ModelSetting, int]], path: Path,
                 progress) -> Path:
    """Runs the reduced fits, fills the sweep rows' ``param_error`` (and notes), writes the fits' CSV."""
    from airr.bench.charts import write_csv
    from airr.bench.param_error import PARAM_COLUMNS, run_param_errors
    from airr.fit.data import FitDataError

    t0 = time.perf_counter()
    progress(f"{PROG}: param_error: reduced fits of {len(settings)} settings x mtf {'/'.join(cfg.mtf_methods)} "
             f"at {', '.join(f'{t:g}' for t in sorted({0.0, *map(float, cfg.angles_deg)}))} deg")
    try:
        fit_rows, found = run_param_errors(cfg, settings, progress=lambda s: progress(f"{PROG}: {s}"))
    except (FitDataError, ValueError) as exc:
        raise BenchError(f"{PROG}: bench.param_error: {' '.join(str(exc).split())}") from None
    for r in rows:
        hit = found.get((r["setting"], int(r["resolution"]), r["mtf_method"], float(r["observation_angle_deg"])))
        if hit is not None:
            r["param_error"] = hit[0]
            r["note"] = "; ".join(x for x in (r["note"], hit[1]) if x)
    progress(f"{PROG}: param_error: {len(fit_rows)} fit rows in {time.perf_counter() - t0:.1f} s")
    return write_csv(path, fit_rows, PARAM_COLUMNS)


def _titles(sw: SweepConfig) -> tuple[str, str]:
    st = sw.stability
    return (
        f"airr-bench {sw.mode}: wall time vs MTF error against a {sw.reference_spp}-spp, "
        f"K={sw.reference_k_lobes:g} reference (same resolution, same estimator)",
        f"1-D stability study of Eq. 6 at 0 deg (analytic model vs renderer captures; not the full fit): "
        f"L = {st.floating_distance_mm:g} mm, {st.resolution} px, a = {st.a:g}, c = {st.c_mm:g} mm",
    )


def _fit_stability_title(sw: SweepConfig, rows: list[dict]) -> str:
    st = sw.fit_stability
    head = rows[0] if rows else {}
    return (f"Stability of the fit (reduced airr-fit: stage 1 + stage 3 at 0 deg; airr-synth datasets at L = "
            f"{', '.join(f'{d:g}' for d in st.distances_mm)} mm): a = {st.a:g}, c = {st.c_mm:g} mm, mu = {st.mu:g}; "
            f"{len({r['seed'] for r in rows})} seeds per cell\ncommit {head.get('commit', '?')}, optim.gradient={head.get('optim_gradient', '?')}")


def _redraw(out: Path, prefix: str, sw: SweepConfig, progress) -> dict[str, Path]:
    """``charts_only=true``: the charts again from the CSVs in ``out`` (nothing measured)."""
    from airr.bench.charts import plot_fit_stability, plot_stability, plot_time_vs_error, read_csv

    sweep = out / f"{prefix}_sweep.csv"
    fit_stab = out / f"{prefix}_fits.csv"
    if not sweep.is_file() and not fit_stab.is_file():
        raise BenchError(f"{PROG}: charts_only=true needs {str(sweep)!r} or {str(fit_stab)!r}; run without charts_only first")
    t_sweep, t_stab = _titles(sw)
    files = {}
    if sweep.is_file():
        files["time_vs_error_png"] = plot_time_vs_error(read_csv(sweep), out / f"{prefix}_time_vs_error.png", title=t_sweep)
    if fit_stab.is_file():
        rows = read_csv(fit_stab)
        files["fit_stability_png"] = plot_fit_stability(rows, out / f"{prefix}_fits.png",
                                                        title=_fit_stability_title(sw, rows))
    init, c = out / f"{prefix}_stability_init.csv", out / f"{prefix}_stability_c.csv"
    if init.is_file() and c.is_file():
        files["stability_png"] = plot_stability(read_csv(init), read_csv(c), out / f"{prefix}_stability.png", title=t_stab)
    progress(f"{PROG}: redrew {len(files)} charts in {out} from its CSVs")
    return files


@hydra.main(version_base="1.3", config_path=str(CONF_DIR), config_name="bench")
def _app(cfg: DictConfig) -> None:
    from hydra.core.hydra_config import HydraConfig
    from hydra.utils import get_original_cwd

    overrides = list(HydraConfig.get().overrides.task)
    env = [f"OMP_WAIT_POLICY={os.environ['OMP_WAIT_POLICY']}"] if "OMP_WAIT_POLICY" in os.environ else []
    command = " ".join([*env, "python -m airr.bench", *map(shlex.quote, overrides)])
    run_reporting_errors(PROG, lambda: run(cfg, cwd=get_original_cwd(), command=command), (BenchError,))


def main(argv: list[str] | None = None) -> None:
    """Entry point of ``airr-bench`` (``python -m airr.bench``); ``argv`` defaults to
    ``sys.argv[1:]``."""
    main_with_precheck(PROG, argv, _app, conf_dir=CONF_DIR, config_name="bench", job_name="bench", check=_check)


if __name__ == "__main__":
    main()
