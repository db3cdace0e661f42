"""Speed/accuracy benchmarks of the model settings (issue 6): ``airr-bench``.

* :func:`airr.bench.sweep.measure_setting`: wall time, peak memory and MTF error of one setting;
* :mod:`airr.bench.charts`: CSV, Pareto front, time-against-error and stability charts;
* :mod:`airr.bench.stability`: a 1-D stability study of Eq. 6 at 0 degrees;
* :mod:`airr.bench.app`: the Hydra app (``python -m airr.bench``).
"""
from __future__ import annotations

from airr.bench.charts import pareto_front, plot_stability, plot_time_vs_error, read_csv, write_csv
from airr.bench.stability import StabilityConfig, run_stability
from airr.bench.sweep import COLUMNS, PeakRSS, measure_setting

__all__ = [
    "COLUMNS",
    "PeakRSS",
    "StabilityConfig",
    "measure_setting",
    "pareto_front",
    "plot_stability",
    "plot_time_vs_error",
    "read_csv",
    "run_stability",
    "write_csv",
]
