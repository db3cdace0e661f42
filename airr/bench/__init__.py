"""Benchmarks: commands that print (and record) measured figures; tests assert behaviour.

The speed/accuracy sweep of the model settings, ``airr-bench``:

* :func:`airr.bench.sweep.measure_setting`: wall time, peak memory and MTF error of one setting;
* :mod:`airr.bench.charts`: CSV, Pareto front, time-against-error and stability charts;
* :mod:`airr.bench.stability`: a 1-D stability study of Eq. 6 at 0 degrees;
* :mod:`airr.bench.fitting`: reduced fits with airr-fit's own config and stages, parameter errors;
* :mod:`airr.bench.param_error`: the sweep's ``param_error`` column (a reduced fit per setting);
* :mod:`airr.bench.fit_stability`: the stability of the fit itself (success rates);
* :mod:`airr.bench.app`: the Hydra app (``python -m airr.bench``).

Single benchmarks, each run as ``python -m airr.bench.<name> [KEY=VALUE ...]`` (Hydra
overrides of its settings dataclass, :mod:`airr.bench.command`; ``--help`` lists them), from
the repository root where it writes under ``data/benchmarks``:

* :mod:`airr.bench.render_speed`: primal render and gradient pass time, peak memory;
* :mod:`airr.bench.display_edge`: gradient bias at the source display's edge against a and size;
* :mod:`airr.bench.corner_cube`: corner-cube ray simulation and ray-shift table throughput;
* :mod:`airr.bench.reduced_model`: the reduced (analytic) model's time and sampling error;
* :mod:`airr.bench.mtf_speed`: the MTF estimators' time (``data/benchmarks/mtf_speed.csv``);
* :mod:`airr.bench.mtf_stray_paths`: the stray paths' effect on the MTF, with noise floors;
* :mod:`airr.bench.default_fit`: the default ``airr-fit`` run's wall time and parameter errors;
* :mod:`airr.bench.mtf_accuracy`: the MTF estimators against analytic truth
  (``data/benchmarks/mtf_accuracy.{csv,png}``);
* :mod:`airr.bench.mtf_stability`: where each MTF estimator fails, and that it says so
  (``data/benchmarks/mtf_stability.{csv,png}``);
* :mod:`airr.bench.real_captures`: the real captures' mean MTF against floating distance, the
  tone curve's effect, the two D = 30 mm shots;
* :mod:`airr.bench.jpeg_chain`: a render through 8-bit sRGB JPEG against 16-bit linear PNG,
  both through ``airr-ingest``.
"""
from __future__ import annotations

from airr.bench.charts import (
    pareto_front,
    plot_fit_stability,
    plot_stability,
    plot_time_vs_error,
    read_csv,
    write_csv,
)
from airr.bench.fit_stability import FitStabilityConfig, run_fit_stability
from airr.bench.fitting import TOLERANCES, FitEstimate, ParamErrors, fit_config, param_errors, reduced_fit
from airr.bench.param_error import ParamErrorConfig, run_param_errors
from airr.bench.stability import StabilityConfig, run_stability
from airr.bench.sweep import COLUMNS, PeakRSS, measure_setting

__all__ = [
    "COLUMNS",
    "TOLERANCES",
    "FitEstimate",
    "FitStabilityConfig",
    "ParamErrorConfig",
    "ParamErrors",
    "PeakRSS",
    "StabilityConfig",
    "fit_config",
    "measure_setting",
    "param_errors",
    "pareto_front",
    "plot_fit_stability",
    "plot_stability",
    "plot_time_vs_error",
    "read_csv",
    "reduced_fit",
    "run_fit_stability",
    "run_param_errors",
    "run_stability",
    "write_csv",
]
