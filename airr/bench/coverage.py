"""The coverage study: does the fit's reported uncertainty hold, and how close is it to the
information limit?

One **job** (``airr-bench bench=coverage``, a Hydra multirun: one job per truth and seed)
renders an airr-synth dataset from one truth of ``truths`` with camera/render seed ``seed``,
fits it with ``airr-fit`` (a subprocess, as typed: ``data.root=<dataset>`` plus
``fit_overrides``), reads the fit's ``results.json`` and computes the Cramer-Rao bound at the
truth (:func:`airr.fit.information.cramer_rao`: the dataset's 0-degree captures, its camera
and its renders' spp as recorded in the manifest). It writes one CSV row
(:data:`ROW_COLUMNS`) to ``<out>/coverage_rows/t<truth>_s<seed>.csv``: the error against
the truth, the reported interval and ``c_identified``, and the bound. Fields the fit does not
report (``c_mm_stderr``, ``c_mm_interval``, ``c_mm_crb``, ``c_identified``, per angle
``a_stderr``, ``a_interval``, ``mu_stderr``, ``mu_interval``) stay empty and the row's
``note`` says "not reported by this fit"; nothing is invented.

The **summary** (``airr-bench bench=coverage_summary``, :func:`summarize_coverage`) reads the
rows and writes, per truth and over all of them, for c_mm (and a, mu at 0 degrees):

* bias: the mean error, with its standard error (sample std / sqrt(n));
* RMS error and RMS error / CRB (the efficiency: 1 for an efficient unbiased fit; the CRB is
  the mean of the rows' bounds);
* coverage of the 90 % intervals: the fraction of fits whose interval holds the truth, with
  its binomial standard error sqrt(p (1 - p) / n) (n the fits that report an interval);
* for c: the fraction of ``c_identified: true`` fits with the truth outside their interval
  (the fit claims to know c and is wrong);

and a chart (error / CRB against c a / (pi R) at the shortest distance, R = d_rr + L, each
fit's interval drawn in the same units) as PNG.

Why the defaults (``conf/bench/coverage.yaml``): 6 truths with c a / (pi R) = 0.1 .. 1.2 at
L = 50 mm (a = 1400 at 0 degrees, c from 0.1 to 1.2 mm), 3 seeds each, captures of 64² px
over 12.8 mm (0.2 mm pixels: Nyquist 2.5 lp/mm, above the fit's 1 lp/mm band), 3 distances
(50, 150, 250 mm: the slope in L that separates c from a) at 0 degrees and one oblique angle
(30 degrees, at the shortest distance: the fit's stages 2 and 3 run), 64 spp renders (the
captures' Monte Carlo noise stays below the camera's shot noise on most pixels and is in
the bound), a 2048² source texture, and airr-fit with ``model=analytic`` (the reduced model at
0 degrees, the renderer at the oblique angle), several times faster than the default rendered
fit, so the 18 jobs fit in about half an hour on 2 cores (the job times: docs/benchmarks.md,
"Figures behind the other modules' docstrings").
The bound leaves out the fit's own render noise and the reduced model's error against the
renderer: an RMS/CRB above 1 measures those, the estimator's inefficiency and its bias together.
"""
from __future__ import annotations

import csv
import json
import math
import os
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Dict, List, Optional, Sequence

from airr._validate import is_number

__all__ = [
    "NOT_REPORTED",
    "ROW_COLUMNS",
    "SUMMARY_COLUMNS",
    "ACCEPTANCE_COLUMNS",
    "CoverageConfig",
    "acceptance",
    "CoverageTruth",
    "check_coverage",
    "plot_coverage",
    "read_rows",
    "row_from_results",
    "run_coverage_job",
    "summarize_coverage",
    "write_summary",
]

_API = "airr.bench.coverage"
#: The note of a field the fit's results.json does not hold.
NOT_REPORTED = "not reported by this fit"
#: The level of the fit's intervals.
INTERVAL_LEVEL = 0.90

ROW_COLUMNS = (
    "truth", "seed", "arm", "c_true_mm", "a_true", "mu_true", "c_over_blur", "shortest_mm", "distances_mm",
    "oblique_deg", "resolution", "synth_spp",
    "c_hat_mm", "c_err_mm", "c_rel_err", "c_stderr_mm", "c_lo_mm", "c_hi_mm", "c_covered", "c_identified",
    "c_crb_mm", "c_crb_fit_mm", "c_err_over_crb",
    "a_hat", "a_err", "a_stderr", "a_lo", "a_hi", "a_covered", "a_crb", "a_err_over_crb",
    "mu_hat", "mu_err", "mu_stderr", "mu_lo", "mu_hi", "mu_covered", "mu_crb", "mu_err_over_crb",
    "a_oblique_true", "a_oblique_hat", "a_oblique_err", "a_oblique_lo", "a_oblique_hi", "a_oblique_covered",
    "noise_origin", "synth_seconds", "fit_seconds", "crb_seconds", "fit_command", "note",
)

SUMMARY_COLUMNS = (
    "group", "c_over_blur", "parameter", "n", "bias", "bias_stderr", "rms_error", "crb", "rms_over_crb",
    "n_interval", "coverage", "coverage_stderr", "n_identified", "identified_outside", "note",
)


@dataclass
class CoverageTruth:
    """One truth: the corner size and, per angle, a and mu (0 degrees and the oblique one)."""

    c_mm: float = 0.5
    a: float = 1400.0
    mu: float = 0.85
    a_oblique: float = 1160.0
    mu_oblique: float = 0.77
    #: this truth's oblique angle (deg); None: the study's ``oblique_deg``
    oblique_deg: Optional[float] = None


def _default_truths() -> list[CoverageTruth]:
    # c a / (pi R) at L = 50 mm, R = 450 mm, a = 1400: 0.1, 0.2, 0.35, 0.5, 0.8, 1.2
    return [CoverageTruth(c_mm=round(r * math.pi * 450.0 / 1400.0, 4)) for r in (0.1, 0.2, 0.35, 0.5, 0.8, 1.2)]


@dataclass
class CoverageConfig:
    """``bench.coverage`` (``conf/bench/coverage.yaml``, ``coverage_summary.yaml``)."""

    enabled: bool = False  #: run one job (the multirun sweeps ``truth`` and ``seed``)
    summary: bool = False  #: read the rows in ``<out>/coverage_rows`` and write the summary
    truths: list[CoverageTruth] = field(default_factory=_default_truths)
    truth: int = 0  #: index into ``truths`` of this job
    seed: int = 0  #: airr-synth seed of this job (camera and renders); the fit's render.seed is 1 + seed
    distances_mm: list[float] = field(default_factory=lambda: [50.0, 150.0, 250.0])
    oblique_deg: float = 30.0  #: the one oblique angle (at the shortest distance); 0: none
    synth_spp: int = 64
    synth_overrides: list[str] = field(
        default_factory=lambda: ["scene.resolution=64", "texture_resolution=2048"]
    )  #: more airr-synth overrides (conf/synth.yaml)
    fit_overrides: list[str] = field(default_factory=lambda: ["plots=false", "progress=false", "model=analytic"])
    #: more fits of the same dataset, by arm name: each arm's overrides after ``fit_overrides``
    #: (its rows carry the arm's name; the main fit's arm is ``main_arm``)
    arms: Dict[str, List[str]] = field(default_factory=dict)
    main_arm: str = "main"
    keep_datasets: bool = False  #: keep each job's dataset and fit folder under ``<out>/coverage_jobs``
    fit_timeout_s: float = 3600.0


def check_coverage(cfg: CoverageConfig) -> None:
    """Raises ValueError naming a bad field (one line)."""
    if not cfg.truths:
        raise ValueError(f"{_API}: truths is empty; allowed: a non-empty list of {{c_mm, a, mu, a_oblique, mu_oblique}}")
    for i, t in enumerate(cfg.truths):
        for name in ("c_mm", "a", "mu", "a_oblique", "mu_oblique"):
            v = getattr(t, name)
            if not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0) or (name.startswith("mu") and v > 1):
                allowed = "> 0 and <= 1" if name.startswith("mu") else "> 0"
                raise ValueError(f"{_API}: truths[{i}].{name}={v!r} out of range; allowed: {allowed}")
    if cfg.enabled and not 0 <= cfg.truth < len(cfg.truths):
        raise ValueError(f"{_API}: truth={cfg.truth!r} out of range; allowed: 0..{len(cfg.truths) - 1} (an index into truths)")
    if cfg.seed < 0:
        raise ValueError(f"{_API}: seed={cfg.seed!r} out of range; allowed: an integer >= 0")
    if len(cfg.distances_mm) < 2 or any(not d > 0 for d in cfg.distances_mm):
        raise ValueError(f"{_API}: distances_mm={list(cfg.distances_mm)!r}; allowed: two or more distances > 0 (mm)")
    if not 0 <= abs(cfg.oblique_deg) <= 40:
        raise ValueError(f"{_API}: oblique_deg={cfg.oblique_deg!r} out of range; allowed: -40..40 (0: none)")
    for i, t in enumerate(cfg.truths):
        if t.oblique_deg is not None and not 0 <= abs(float(t.oblique_deg)) <= 40:
            raise ValueError(f"{_API}: truths[{i}].oblique_deg={t.oblique_deg!r} out of range; allowed: -40..40 (0: none) "
                             "or null (the study's oblique_deg)")
    if cfg.main_arm in cfg.arms:
        raise ValueError(f"{_API}: arms has the main arm's name {cfg.main_arm!r}; allowed: other names")
    if cfg.synth_spp < 1:
        raise ValueError(f"{_API}: synth_spp={cfg.synth_spp!r} out of range; allowed: an integer >= 1")


# --- one job ----------------------------------------------------------------------------------


def _num(x: Any) -> float | None:
    """``x`` as a float where it is a finite number (not a bool), else None."""
    return float(x) if is_number(x) and math.isfinite(x) else None


def _interval(x: Any) -> tuple[float, float] | None:
    if isinstance(x, (list, tuple)) and len(x) == 2 and all(_num(v) is not None for v in x):
        return float(x[0]), float(x[1])
    return None


def _angle_entry(results: dict, angle: float) -> dict:
    for row in results.get("angles") or []:
        if isinstance(row, dict) and abs(float(row.get("observation_angle_deg", 1e9)) - angle) <= 1e-6:
            return row
    return {}


def row_from_results(results: dict, truth: CoverageTruth, bound: Any | None, oblique_deg: float) -> dict[str, Any]:
    """The fit's part of a row: estimates, errors, reported intervals, coverage and the bound.

    Fields absent from ``results`` are None (an empty CSV cell); ``note`` lists them.

    Args:
        results: the fit's results.json as a dict.
        truth: the truth the dataset was rendered from.
        bound: :class:`airr.fit.CramerRaoBound` at the truth, or None.
        oblique_deg: the oblique angle (0: none).
    """
    missing: list[str] = []
    row: dict[str, Any] = {}

    def need(name: str, value: Any) -> Any:
        if value is None:
            missing.append(name)
        return value

    def fill(prefix: str, true: float, hat: Any, stderr: Any, interval: Any, crb: float | None, names: tuple[str, str]):
        hat_v = _num(hat)
        row[f"{prefix}_hat{'_mm' if prefix == 'c' else ''}"] = hat_v
        err = None if hat_v is None else hat_v - true
        row[f"{prefix}_err{'_mm' if prefix == 'c' else ''}"] = err
        row[f"{prefix}_stderr{'_mm' if prefix == 'c' else ''}"] = need(names[0], _num(stderr))
        iv = need(names[1], _interval(interval))
        unit = "_mm" if prefix == "c" else ""
        row[f"{prefix}_lo{unit}"] = None if iv is None else iv[0]
        row[f"{prefix}_hi{unit}"] = None if iv is None else iv[1]
        row[f"{prefix}_covered"] = None if iv is None else bool(iv[0] <= true <= iv[1])
        if crb is not None:
            row[f"{prefix}_crb{unit}"] = crb
            row[f"{prefix}_err_over_crb"] = None if err is None or not crb > 0 else err / crb

    zero = _angle_entry(results, 0.0)
    sig = bound.sigma if bound is not None else {}
    fill("c", truth.c_mm, results.get("c_mm"), results.get("c_mm_stderr"), results.get("c_mm_interval"),
         sig.get("c_mm"), ("c_mm_stderr", "c_mm_interval"))
    row["c_rel_err"] = None if row["c_err_mm"] is None else row["c_err_mm"] / truth.c_mm
    ident = results.get("c_identified")
    row["c_identified"] = need("c_identified", ident if isinstance(ident, bool) else None)
    row["c_crb_fit_mm"] = need("c_mm_crb", _num(results.get("c_mm_crb")))
    fill("a", truth.a, zero.get("a"), zero.get("a_stderr"), zero.get("a_interval"), sig.get("a"),
         ("angles[0].a_stderr", "angles[0].a_interval"))
    fill("mu", truth.mu, zero.get("mu"), zero.get("mu_stderr"), zero.get("mu_interval"), sig.get("mu"),
         ("angles[0].mu_stderr", "angles[0].mu_interval"))
    if oblique_deg:
        ob = _angle_entry(results, float(oblique_deg))
        a_hat = _num(ob.get("a"))
        row["a_oblique_true"] = truth.a_oblique
        row["a_oblique_hat"] = a_hat
        row["a_oblique_err"] = None if a_hat is None else a_hat - truth.a_oblique
        iv = need(f"angles[{oblique_deg:g}].a_interval", _interval(ob.get("a_interval")))
        row["a_oblique_lo"], row["a_oblique_hi"] = (None, None) if iv is None else iv
        row["a_oblique_covered"] = None if iv is None else bool(iv[0] <= truth.a_oblique <= iv[1])
    row["note"] = f"{', '.join(missing)}: {NOT_REPORTED}" if missing else ""
    return row


def _fit(ds: Path, run_dir: Path, overrides: Sequence[str], seed: int, timeout: float) -> tuple[dict, float, str]:
    """airr-fit on ``ds`` in a subprocess (this package first on the path; absolute paths, so
    the working directory does not matter); results.json."""
    repo = Path(__file__).resolve().parents[2]
    args = [f"data.root={ds}", f"hydra.run.dir={run_dir}", f"render.seed={1 + seed}", "resume=false", *overrides]
    env = dict(os.environ)
    env["PYTHONPATH"] = str(repo) + os.pathsep + env.get("PYTHONPATH", "")
    env.pop("HYDRA_FULL_ERROR", None)
    t0 = time.perf_counter()
    proc = subprocess.run([sys.executable, "-m", "airr.fit", *args], env=env, capture_output=True, text=True,
                          timeout=timeout)
    seconds = time.perf_counter() - t0
    command = " ".join(["python -m airr.fit", *args])
    if proc.returncode != 0:
        tail = " ".join((proc.stderr.strip().splitlines() or ["(no stderr)"])[-1].split())
        raise RuntimeError(f"{_API}: airr-fit exited with status {proc.returncode}: {tail}")
    return json.loads((run_dir / "results.json").read_text()), seconds, command


def run_coverage_job(cfg: CoverageConfig, out: Path, progress: Callable[[str], None] = print) -> tuple[dict, Path]:
    """One job: synthesise, fit (once per arm), bound; writes and returns its rows.

    Returns:
        (row, path): the main arm's row (:data:`ROW_COLUMNS`) and
        ``<out>/coverage_rows/t<truth>_s<seed>.csv``, which holds one row per arm.

    Raises:
        ValueError: bad config (one line); RuntimeError: a fit failed.
    """
    from airr.bench.charts import write_csv
    from airr.bench.fitting import synth_config
    from airr.data.synth import AngleTruth, GroundTruth, synthesize
    from airr.fit.information import cramer_rao

    check_coverage(cfg)
    t = cfg.truths[cfg.truth]
    oblique = float(cfg.oblique_deg if t.oblique_deg is None else t.oblique_deg)
    angles = [AngleTruth(0.0, t.a, t.mu)]
    if oblique:
        angles.append(AngleTruth(oblique, t.a_oblique, t.mu_oblique))
    truth = GroundTruth(c_mm=float(t.c_mm), angles=tuple(angles))
    ang_list = [0.0] + ([oblique] if oblique else [])
    scfg = synth_config([f"seed={cfg.seed}", f"spp={cfg.synth_spp}", *cfg.synth_overrides])
    shortest = min(float(d) for d in cfg.distances_mm)
    r_min = scfg.scene.retroreflector_distance_mm + shortest
    tag = f"t{cfg.truth}_s{cfg.seed}"
    jobs = out / "coverage_jobs"
    jobs.mkdir(parents=True, exist_ok=True)
    if cfg.keep_datasets:  # <out>/coverage_jobs/t<truth>_s<seed>/{dataset,fit}, replaced on a rerun
        import shutil

        base = jobs / tag
        shutil.rmtree(base, ignore_errors=True)
        base.mkdir()
    else:
        base = Path(tempfile.mkdtemp(prefix=f".{tag}-", dir=jobs))
    arms = {cfg.main_arm: [], **{name: list(extra) for name, extra in cfg.arms.items()}}
    fits: dict[str, tuple[dict, float, str]] = {}
    try:
        t0 = time.perf_counter()
        ds_path = base / "dataset"
        ds = synthesize(truth, scfg.scene, list(cfg.distances_mm), ang_list, ds_path, spp=scfg.spp,
                        texture_resolution=scfg.texture_resolution, noise=scfg.noise, seed=scfg.seed, layout="stages")
        synth_s = time.perf_counter() - t0
        progress(f"coverage {tag}: dataset in {synth_s:.1f} s (c={t.c_mm:g} mm, c a/(pi R)={t.c_mm * t.a / (math.pi * r_min):.3g})")
        for name, extra in arms.items():
            run_dir = base / ("fit" if name == cfg.main_arm else f"fit_{name}")
            fits[name] = _fit(ds_path, run_dir, [*cfg.fit_overrides, *extra], cfg.seed, cfg.fit_timeout_s)
            progress(f"coverage {tag} [{name}]: fit in {fits[name][1]:.1f} s: c_mm={fits[name][0].get('c_mm')}")
        t0 = time.perf_counter()
        bound = cramer_rao(ds, t.a, t.c_mm, t.mu)
        crb_s = time.perf_counter() - t0
        progress(f"coverage {tag}: bound in {crb_s:.1f} s: sigma_c={bound.sigma['c_mm']:.4g} mm")
    finally:
        if not cfg.keep_datasets:
            import shutil

            shutil.rmtree(base, ignore_errors=True)
    rows = []
    for name, (results, fit_s, command) in fits.items():
        rows.append({
            "truth": cfg.truth, "seed": cfg.seed, "arm": name, "c_true_mm": t.c_mm, "a_true": t.a, "mu_true": t.mu,
            "c_over_blur": t.c_mm * t.a / (math.pi * r_min), "shortest_mm": shortest,
            "distances_mm": " ".join(f"{float(d):g}" for d in cfg.distances_mm), "oblique_deg": oblique,
            "resolution": scfg.scene.resolution, "synth_spp": scfg.spp,
            **row_from_results(results, t, bound, oblique),
            "noise_origin": bound.noise_origin, "synth_seconds": synth_s, "fit_seconds": fit_s, "crb_seconds": crb_s,
            "fit_command": command,
        })
    final = out / "coverage_rows" / f"{tag}.csv"
    tmp = write_csv(final.with_name(f".{tag}.partial.csv"), [_cells(r) for r in rows], ROW_COLUMNS)
    os.replace(tmp, final)  # a summary never reads half a row
    return rows[0], final


def _cells(row: dict[str, Any]) -> dict[str, Any]:
    """None (not reported) as an empty cell."""
    return {k: (math.nan if v is None else v) for k, v in row.items()}


# --- summary ----------------------------------------------------------------------------------


def read_rows(folder: Path) -> list[dict[str, Any]]:
    """Every row of ``folder/*.csv`` (as written by the jobs), typed: numbers, booleans, None."""
    rows = []
    for p in sorted(Path(folder).glob("*.csv")):
        with open(p, newline="") as fh:
            for r in csv.DictReader(fh):
                rows.append({k: _parse(v) for k, v in r.items()})
    return rows


def _parse(v: str | None) -> Any:
    if v is None or v == "":
        return None
    if v in ("True", "true"):
        return True
    if v in ("False", "false"):
        return False
    try:
        return float(v)
    except ValueError:
        return v


def _stats(rows: Sequence[dict], p: str, group: str, ratio: float | None) -> dict[str, Any]:
    unit = "_mm" if p == "c" else ""
    errs = [r[f"{p}_err{unit}"] for r in rows if r.get(f"{p}_err{unit}") is not None]
    crbs = [r[f"{p}_crb{unit}"] for r in rows if r.get(f"{p}_crb{unit}") is not None]
    cov = [bool(r[f"{p}_covered"]) for r in rows if r.get(f"{p}_covered") is not None]
    n = len(errs)
    out: dict[str, Any] = {"group": group, "c_over_blur": ratio, "parameter": p if p != "c" else "c_mm", "n": n}
    notes = []
    if n:
        bias = sum(errs) / n
        out["bias"] = bias
        out["bias_stderr"] = (math.sqrt(sum((e - bias) ** 2 for e in errs) / (n - 1)) / math.sqrt(n)) if n > 1 else None
        out["rms_error"] = math.sqrt(sum(e * e for e in errs) / n)
        if n == 1:
            notes.append("one fit: no standard error")
    if crbs:
        out["crb"] = sum(crbs) / len(crbs)
        if n and out["crb"] > 0:
            out["rms_over_crb"] = out["rms_error"] / out["crb"]
    out["n_interval"] = len(cov)
    if cov:
        pc = sum(cov) / len(cov)
        out["coverage"] = pc
        out["coverage_stderr"] = math.sqrt(pc * (1 - pc) / len(cov))
    else:
        notes.append(f"intervals: {NOT_REPORTED}")
    if p == "c":
        ident = [r for r in rows if r.get("c_identified") is True]
        reported = [r for r in rows if r.get("c_identified") is not None]
        out["n_identified"] = len(ident)
        with_iv = [r for r in ident if r.get("c_covered") is not None]
        if with_iv:
            out["identified_outside"] = sum(1 for r in with_iv if not r["c_covered"]) / len(with_iv)
        if not reported:
            notes.append(f"c_identified: {NOT_REPORTED}")
    out["note"] = "; ".join(notes)
    return out


def summarize_coverage(rows: Sequence[dict[str, Any]]) -> list[dict[str, Any]]:
    """Summary rows (:data:`SUMMARY_COLUMNS`): per truth (``group`` = ``truth <i>``) and over all
    rows (``group`` = ``all``), for c_mm, a and mu at 0 degrees (the module docstring says
    what each column is). Missing fields give empty cells and a note, never a number."""
    out = []
    arms = list(dict.fromkeys(_arm(r) for r in rows))
    for arm in arms:
        mine = [r for r in rows if _arm(r) == arm]
        label = "" if arms == ["main"] else f"{arm} "
        for t in sorted({int(r["truth"]) for r in mine}):
            sub = [r for r in mine if int(r["truth"]) == t]
            ratio = sub[0].get("c_over_blur")
            for p in ("c", "a", "mu"):
                out.append(_stats(sub, p, f"{label}truth {t}", ratio))
        for p in ("c", "a", "mu"):
            out.append(_stats(mine, p, f"{label}all", None))
    return out


ACCEPTANCE_COLUMNS = ("arm", "criterion", "measured", "target", "met", "n")
#: Tolerances of "recovered": |a error| (relative, at 0 degrees and the oblique angle),
#: |c_mm error| (relative), |mu error| (absolute).
RECOVERED = {"a": 0.03, "c_mm": 0.05, "mu": 0.01}
#: The fit's default bounds (conf/stages/default.yaml): an estimate within 1 % of one must
#: carry the fit's "not identified" flag, which the rows do not hold, so it is listed.
DEFAULT_BOUNDS = {"a": (100.0, 20000.0), "c_mm": (0.01, 5.0)}


def acceptance(rows: Sequence[dict[str, Any]]) -> list[dict[str, Any]]:
    """The study's acceptance figures per arm (:data:`ACCEPTANCE_COLUMNS`), each with what it
    measured, its target and whether it is met (None where the rows cannot tell):

    * the 90 % intervals hold the truth for 80-97 % of (parameter, fit) pairs (c_mm, a at
      0 degrees, a at the oblique angle, mu at 0 degrees);
    * identified fits (``c_identified``) recover the truth within :data:`RECOVERED` in at
      least 90 %;
    * at most 5 % of fits claim c identified with the truth outside its interval;
    * per truth (at least 2 seeds), the mean error of a and of c_mm is within 0.5 of the
      mean stated standard error;
    * RMS(c_mm) is at most 2 x the CRB at every truth whose CRB is under 5 % of c;
    * no estimate within 1 % of a default bound (such an estimate needs the fit's flag).
    """
    out = []
    for arm in dict.fromkeys(_arm(r) for r in rows):
        mine = [r for r in rows if _arm(r) == arm]

        def row(criterion: str, measured: str, target: str, met: bool | None, n: int) -> None:
            out.append({"arm": arm, "criterion": criterion, "measured": measured, "target": target,
                        "met": met, "n": n})

        pairs = [r[k] for r in mine for k in ("c_covered", "a_covered", "a_oblique_covered", "mu_covered")
                 if r.get(k) is not None]
        held = sum(bool(v) for v in pairs)
        frac = held / len(pairs) if pairs else None
        row("90 % intervals hold the truth", "-" if frac is None else f"{held} of {len(pairs)} ({100 * frac:.0f} %)",
            "80-97 %", None if frac is None else 0.80 <= frac <= 0.97, len(pairs))

        ident = [r for r in mine if r.get("c_identified") is True]
        rec = [r for r in ident if _recovered(r)]
        frac = len(rec) / len(ident) if ident else None
        row("identified fits recover the truth (a 3 %, c 5 %, mu 0.01)",
            "-" if frac is None else f"{len(rec)} of {len(ident)} ({100 * frac:.0f} %)", ">= 90 %",
            None if frac is None else frac >= 0.90, len(ident))

        told = [r for r in mine if r.get("c_identified") is not None and r.get("c_covered") is not None]
        wrong = sum(1 for r in told if r["c_identified"] and not r["c_covered"])
        frac = wrong / len(told) if told else None
        row("fits that claim c identified with the truth outside",
            "-" if frac is None else f"{wrong} of {len(told)} ({100 * frac:.0f} %)", "<= 5 %",
            None if frac is None else frac <= 0.05, len(told))

        for p, err_key, se_key in (("c_mm", "c_err_mm", "c_stderr_mm"), ("a", "a_err", "a_stderr")):
            checked, failing = 0, []
            for t in sorted({int(r["truth"]) for r in mine}):
                sub = [r for r in mine if int(r["truth"]) == t and r.get(err_key) is not None and r.get(se_key)]
                if len(sub) < 2:
                    continue
                checked += 1
                mean_err = sum(r[err_key] for r in sub) / len(sub)
                sigma = sum(r[se_key] for r in sub) / len(sub)
                if abs(mean_err) > 0.5 * sigma:
                    failing.append(f"truth {t}: {mean_err / sigma:+.2f} sigma")
            row(f"per truth, mean {p} error within 0.5 stated sigma",
                f"{checked - len(failing)} of {checked} truths" + (f" ({'; '.join(failing)})" if failing else ""),
                "every truth", None if not checked else not failing, checked)

        checked, failing = 0, []
        for t in sorted({int(r["truth"]) for r in mine}):
            sub = [r for r in mine if int(r["truth"]) == t and r.get("c_err_mm") is not None and r.get("c_crb_mm")]
            if not sub or not sum(r["c_crb_mm"] for r in sub) / len(sub) < 0.05 * sub[0]["c_true_mm"]:
                continue
            checked += 1
            rms = math.sqrt(sum(r["c_err_mm"] ** 2 for r in sub) / len(sub))
            crb = sum(r["c_crb_mm"] for r in sub) / len(sub)
            if rms > 2.0 * crb:
                failing.append(f"truth {t}: {rms / crb:.2f}x")
        row("RMS(c) <= 2 x CRB where the CRB is under 5 %",
            f"{checked - len(failing)} of {checked} truths" + (f" ({'; '.join(failing)})" if failing else ""),
            "every such truth", None if not checked else not failing, checked)

        near = []
        for r in mine:
            for p, key in (("a", "a_hat"), ("a", "a_oblique_hat"), ("c_mm", "c_hat_mm")):
                v = r.get(key)
                lo, hi = DEFAULT_BOUNDS[p]
                if v is not None and (v <= lo * 1.01 or v >= hi * 0.99):
                    near.append(f"truth {r['truth']} seed {r['seed']} {key}={v:g}")
        row("estimates within 1 % of a default bound (each needs the fit's flag)",
            f"{len(near)}" + (f" ({'; '.join(near)})" if near else ""), "0 unflagged",
            True if not near else None, len(mine))
    return out


def _recovered(r: dict[str, Any]) -> bool:
    checks = [(r.get("c_rel_err"), RECOVERED["c_mm"]), (_rel(r, "a_err", "a_true"), RECOVERED["a"]),
              (_rel(r, "a_oblique_err", "a_oblique_true"), RECOVERED["a"]), (r.get("mu_err"), RECOVERED["mu"])]
    return all(v is None or abs(v) <= tol for v, tol in checks)


def _rel(r: dict[str, Any], err: str, true: str) -> float | None:
    e, t = r.get(err), r.get(true)
    return None if e is None or not t else e / t


def _arm(row: dict[str, Any]) -> str:
    """A row's arm (rows written before arms existed are the main arm's)."""
    return str(row.get("arm") or "main")


def plot_coverage(rows: Sequence[dict[str, Any]], path: Path, title: str = "") -> Path:
    """Error / CRB of c_mm against c a / (pi R) (one point per fit, its interval as a bar in the
    same units, hollow where ``c_identified`` is false or not reported); +-1.645 marks the 90 %
    band of an efficient unbiased fit."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(8, 5))
    seeds = sorted({r["seed"] for r in rows})
    for r in rows:
        crb, err = r.get("c_crb_mm"), r.get("c_err_mm")
        if crb is None or err is None or not crb > 0:
            continue
        x = r["c_over_blur"] * (1 + 0.03 * (seeds.index(r["seed"]) - (len(seeds) - 1) / 2))
        y = err / crb
        ident = r.get("c_identified") is True
        if r.get("c_lo_mm") is not None and r.get("c_hi_mm") is not None:
            lo = (r["c_lo_mm"] - r["c_true_mm"]) / crb
            hi = (r["c_hi_mm"] - r["c_true_mm"]) / crb
            ax.plot([x, x], [lo, hi], color="tab:blue" if r.get("c_covered") else "tab:red", lw=1.2, alpha=0.7)
        ax.plot([x], [y], "o", ms=6, mfc="tab:blue" if ident else "none", mec="k")
    ax.axhline(0, color="k", lw=0.8)
    for s in (-1.645, 1.645):
        ax.axhline(s, color="gray", ls="--", lw=0.8)
    ax.set_xscale("log")
    ax.set_xlabel("c a / (pi R) at the shortest distance (ray-shift blur / diffraction blur)")
    ax.set_ylabel("(c_hat - c) / CRB sigma_c")
    ax.set_title(title or "Coverage study: c error in units of the Cramer-Rao bound\n"
                 "bars: the fit's 90 % interval (blue: holds the truth, red: misses); filled: c_identified")
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def write_summary(out: Path, progress: Callable[[str], None] = print) -> dict[str, Path]:
    """Reads ``out/coverage_rows/*.csv``; writes ``coverage_rows.csv`` (all rows),
    ``coverage_summary.csv``, ``coverage_acceptance.csv`` (:func:`acceptance`) and
    ``coverage.png`` in ``out``.

    Raises:
        ValueError: no rows.
    """
    from airr.bench.charts import write_csv

    rows = read_rows(out / "coverage_rows")
    if not rows:
        raise ValueError(f"{_API}: no rows in {str(out / 'coverage_rows')!r}; run airr-bench bench=coverage out={out} first")
    summary = summarize_coverage(rows)
    verdicts = acceptance(rows)
    first = _arm(rows[0])
    files = {
        "coverage_rows_csv": write_csv(out / "coverage_rows.csv", map(_cells, rows), ROW_COLUMNS),
        "coverage_summary_csv": write_csv(out / "coverage_summary.csv", map(_cells, summary), SUMMARY_COLUMNS),
        "coverage_png": plot_coverage([r for r in rows if _arm(r) == first], out / "coverage.png"),
        "coverage_acceptance_csv": write_csv(out / "coverage_acceptance.csv", verdicts, ACCEPTANCE_COLUMNS),
    }
    for s in summary:
        if s["group"].endswith("all") or s["parameter"] == "c_mm":
            progress(_summary_line(s))
    for a in verdicts:
        verdict = {True: "met", False: "NOT met", None: "cannot tell"}[a["met"]]
        progress(f"{a['arm']}: {a['criterion']}: {a['measured']} (target {a['target']}): {verdict}")
    return files


def _fmt(x: Any, spec: str = ".3g") -> str:
    return "-" if x is None else format(x, spec)


def _summary_line(s: dict[str, Any]) -> str:
    ratio = "" if s.get("c_over_blur") is None else f" (c a/(pi R) {s['c_over_blur']:.3g})"
    line = (f"coverage {s['group']}{ratio} {s['parameter']}: n {s['n']}, bias {_fmt(s.get('bias'))} +- "
            f"{_fmt(s.get('bias_stderr'))}, RMS/CRB {_fmt(s.get('rms_over_crb'))}, 90 % coverage "
            f"{_fmt(s.get('coverage'))} +- {_fmt(s.get('coverage_stderr'))}")
    if s["parameter"] == "c_mm":
        line += f", identified-but-outside {_fmt(s.get('identified_outside'))}"
    return line + (f" [{s['note']}]" if s.get("note") else "")
