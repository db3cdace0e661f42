"""Speed/accuracy benchmarks of the model settings (issue 6): ``airr-bench``.

* :func:`airr.bench.sweep.measure_setting`: wall time, peak memory and MTF error of one setting;
* :mod:`airr.bench.charts`: CSV, Pareto front, time-against-error and stability charts;
* :mod:`airr.bench.stability`: a 1-D stability study of Eq. 6 at 0 degrees;
* :mod:`airr.bench.fitting`: reduced fits with airr-fit's own config and stages, parameter errors;
* :mod:`airr.bench.param_error`: the sweep's ``param_error`` column (a reduced fit per setting);
* :mod:`airr.bench.fit_stability`: the stability of the fit itself (success rates);
* :mod:`airr.bench.app`: the Hydra app (``python -m airr.bench``).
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
