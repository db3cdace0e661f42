"""Prediction and precompensation of a chart and a natural picture under a fit's results.

    python -m airr.bench.precompensation results=outputs/fit/results.json \\
        out=data/benchmarks/precompensation.csv [distance_mm=150] [angle_deg=0] [n=256] [spp=64]

For each picture (:func:`airr.use.samples.chart_picture`, :func:`~airr.use.samples.dead_leaves_picture`,
``n`` px a side, ``pitch_mm`` pixels): the time of one prediction (the renderer at ``spp``),
then :func:`airr.use.precompensate` (defaults: the reduced model at ``angle_deg``, Adam,
``iterations`` steps, ``regularization_weight``) and its check, the renderer at ``check_spp``
with a fresh seed: scale-free RMSE against the intended picture before and after, the
check's Monte Carlo floor, MTF50 of the picture's edge before and after, the times. Prints a
table and writes it as CSV (``out``); nothing is asserted (tests/use does that). ``results``
(a fit's results.json) must be given; one that cannot be read, or without a fit at
``angle_deg``, is refused before anything is rendered.
"""
from __future__ import annotations

import csv
import os
import platform
import time
from dataclasses import dataclass
from pathlib import Path

from omegaconf import MISSING

from airr.bench.command import run_command

PROG = "python -m airr.bench.precompensation"
COLUMNS = ("picture", "px", "width_mm", "floating_distance_mm", "observation_angle_deg", "optimisation_model",
           "iterations", "regularization_weight", "check_spp", "rmse_before", "rmse_after", "rmse_reduction",
           "noise_rmse", "mtf50_before_lpmm", "mtf50_after_lpmm", "source_mean_plain", "source_mean_after",
           "predict_s", "optimise_s", "check_s", "load_1min")


@dataclass
class PrecompensationSettings:
    """The fit (``results``), the pictures (``n`` px at ``pitch_mm``), where they are seen, the
    optimisation and the renderers' samples."""

    results: str = MISSING  #: a fit's results.json
    n: int = 256  #: picture side (px)
    pitch_mm: float = 0.1  #: picture pixel pitch on the display (mm)
    distance_mm: float = 150.0
    angle_deg: float = 0.0
    iterations: int = 60
    regularization_weight: float = 1e-3
    spp: int = 64  #: the prediction's renderer spp
    check_spp: int = 256
    out: str | None = None  #: CSV to write


def _check(s: PrecompensationSettings) -> None:
    """Refuses a results file that cannot be read or has no fit at ``angle_deg``, before anything is rendered."""
    from airr.use.fit_results import load_fit_results

    fit = load_fit_results(s.results)  # PredictionError (a ValueError) naming results='...'
    try:
        fit.at(s.angle_deg)
    except ValueError as exc:
        raise ValueError(str(exc).replace("observation_angle_deg=", "angle_deg=", 1)) from None


def main(argv: list[str] | None = None) -> int:
    """Runs the benchmark; ``argv`` (``key=value`` overrides) defaults to ``sys.argv[1:]``."""
    return run_command(PROG, PrecompensationSettings, _run, argv, check=_check, doc=__doc__)


def _run(args: PrecompensationSettings) -> None:
    from airr.use import precompensate, predict
    from airr.use.samples import chart_picture, dead_leaves_picture

    width = args.n * args.pitch_mm
    rows = []
    print(f"{PROG}: {platform.processor() or platform.machine()}, {os.cpu_count()} cores; results {args.results}")
    for name, pic in (("chart", chart_picture(args.n)), ("dead_leaves", dead_leaves_picture(args.n))):
        t0 = time.perf_counter()
        predict(args.results, pic, width_mm=width, floating_distance_mm=args.distance_mm,
                observation_angle_deg=args.angle_deg, spp=args.spp, band=False)
        predict_s = time.perf_counter() - t0
        res = precompensate(args.results, pic, width_mm=width, floating_distance_mm=args.distance_mm,
                            observation_angle_deg=args.angle_deg, iterations=args.iterations,
                            regularization_weight=args.regularization_weight, check_spp=args.check_spp)
        rec = res.record()
        row = {
            "picture": name, "px": args.n, "width_mm": width, "floating_distance_mm": args.distance_mm,
            "observation_angle_deg": args.angle_deg, "optimisation_model": rec["optimisation_model"],
            "iterations": rec["iterations"], "regularization_weight": args.regularization_weight,
            "check_spp": args.check_spp, "rmse_before": round(res.rmse_before, 5), "rmse_after": round(res.rmse_after, 5),
            "rmse_reduction": round(rec["rmse_reduction"], 4), "noise_rmse": round(res.noise_rmse, 5),
            "mtf50_before_lpmm": rec["mtf50_before_lpmm"] and round(rec["mtf50_before_lpmm"], 4),
            "mtf50_after_lpmm": rec["mtf50_after_lpmm"] and round(rec["mtf50_after_lpmm"], 4),
            "source_mean_plain": round(res.source_mean[0], 4), "source_mean_after": round(res.source_mean[1], 4),
            "predict_s": round(predict_s, 1), "optimise_s": round(res.seconds, 1), "check_s": round(res.check_seconds, 1),
            "load_1min": round(os.getloadavg()[0], 1),
        }
        rows.append(row)
        print("  " + ", ".join(f"{k}={row[k]}" for k in COLUMNS), flush=True)
    if args.out:
        Path(args.out).parent.mkdir(parents=True, exist_ok=True)
        with open(args.out, "w", newline="") as f:
            w = csv.DictWriter(f, fieldnames=COLUMNS)
            w.writeheader()
            w.writerows(rows)
        print(f"{PROG}: wrote {args.out}")


if __name__ == "__main__":
    raise SystemExit(main())
