"""Estimation of the retroreflector parameters: the paper's three stages, with uncertainties.

* :mod:`airr.fit.core`: :func:`fit` (dataset + config -> :class:`FitResult`), the stage sequence.
* :mod:`airr.fit.problem`: the captures measured on the fit's grid, with their noise (FitProblem).
* :mod:`airr.fit.rendering`: rendered curves, the control variate, the renders' own variance.
* :mod:`airr.fit.losses`: Eq. 6 (MTF curves), Eq. 7 (mean-MTF slopes), Eq. 8 (luminance ratio).
* :mod:`airr.fit.likelihood`: the statistical loss (whitened MTF residuals at every capture).
* :mod:`airr.fit.stages`: stage 1 (a, c_mm at 0 degrees), 2 (a per angle), 3 (mu per angle).
* :mod:`airr.fit.optimiser`: Levenberg-Marquardt / torch optimisers; :mod:`airr.fit.search`:
  the derivative-free search of ``mtf=exact``.
* :mod:`airr.fit.uncertainty`, :mod:`airr.fit.report`: intervals, profile of c_mm, the verdict.
* :mod:`airr.fit.checkpoint`, :mod:`airr.fit.outputs`: atomic checkpoints, results and plots.
* :mod:`airr.fit.app`: the Hydra app ``airr-fit`` (``python -m airr.fit``); configs in ``conf/``.
"""
from __future__ import annotations

from airr.fit.config import FitConfig, FitOptions, register_configs
from airr.fit.core import AngleResult, FitResult, fit
from airr.fit.data import FitData, FitDataError, Observation, load_fit_data, render_inline_dataset
from airr.fit.information import CramerRaoBound, cramer_rao  # noqa: F401 (public)
from airr.fit.losses import (
    bin_image,
    bright_mask,
    fitted_slope,
    frequency_grid,
    luminance_ratio,
    mean_mtf,
    mtf_curve_loss,
    reflectance_loss,
    slope_loss,
)

__all__ = [
    "AngleResult",
    "FitConfig",
    "FitOptions",
    "FitResult",
    "FitData",
    "FitDataError",
    "Observation",
    "bin_image",
    "fit",
    "bright_mask",
    "fitted_slope",
    "frequency_grid",
    "load_fit_data",
    "luminance_ratio",
    "mean_mtf",
    "mtf_curve_loss",
    "reflectance_loss",
    "register_configs",
    "render_inline_dataset",
    "slope_loss",
]
