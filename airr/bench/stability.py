"""A 1-D stability study of Eq. 6 at 0 degrees (NOT the full airr-fit pipeline).

What it does, honestly labelled: captures are rendered by the Mitsuba renderer at the truth
(``spp`` samples, then Gaussian pixel noise of ``noise_std`` times the edge step), their MTF
is measured with the exact estimator, and one parameter is recovered by minimising Eq. 6,
the mean squared difference of the measured and the modelled MTF over 0 < f <= f_max, with
the model the analytic image (:func:`airr.reduced.render_midair_analytic`, measured by the
same estimator on the same ROI). The other parameters are held at the truth.

* ``a`` from an initial guess ``a0 = ratio * a_true``: a derivative-free local search
  (Nelder-Mead in log a, from a0). Success: |a_hat / a_true - 1| < ``success_tolerance``.
* ``c`` with a known: a bounded search in log c over the whole table range, for corner sizes
  from far below to about the diffraction blur (c a / (pi R), the ratio of c to the distance
  pi R / a of the sinc²'s first zero at the image plane).

To keep it cheap the model's MTF is tabulated on a log-spaced grid of the parameter (the
analytic image is deterministic and smooth in a and c) and interpolated linearly in log a
(log c); the search range is the table's range, outside it the loss is held at the edge value.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np

from airr.scene import SceneConfig

if TYPE_CHECKING:
    from airr.mtf import MTFOnGrid

__all__ = ["StabilityConfig", "run_stability", "INIT_COLUMNS", "C_COLUMNS"]

INIT_COLUMNS = ("study", "spp", "noise_std", "seed", "init_ratio", "a_true", "a0", "a_hat", "rel_error", "success",
                "loss", "evaluations")
C_COLUMNS = ("study", "spp", "noise_std", "seed", "a", "c_true_mm", "c_hat_mm", "rel_error", "c_over_blur",
             "blur_mm", "loss")


@dataclass
class StabilityConfig:
    """The study's settings (``conf/bench/*.yaml``, key ``stability``)."""

    enabled: bool = True
    resolution: int = 64
    floating_distance_mm: float = 100.0
    a: float = 600.0
    c_mm: float = 0.3
    mu: float = 0.8
    f_max: float = 1.0
    spps: list[int] = field(default_factory=lambda: [16, 64, 256])
    noise_stds: list[float] = field(default_factory=lambda: [0.0, 0.01, 0.03])
    seeds: int = 3
    init_ratios: list[float] = field(default_factory=lambda: [0.2, 0.35, 0.5, 0.7, 0.85, 1.2, 1.5, 2.0, 3.0, 5.0, 8.0])
    success_tolerance: float = 0.03
    a_table_ratios: list[float] = field(default_factory=lambda: [1 / 6, 10.0])  #: the a table spans a * these
    a_table_points: int = 97
    c_values_mm: list[float] = field(default_factory=lambda: [0.02, 0.05, 0.1, 0.2, 0.4, 0.8, 1.6])
    c_spp: int = 256
    c_noise_stds: list[float] = field(default_factory=lambda: [0.0, 0.01])
    c_table_mm: list[float] = field(default_factory=lambda: [0.005, 4.0])  #: the c table's range
    c_table_points: int = 97


def _mtf(img: np.ndarray, pitch: float) -> MTFOnGrid:
    """The exact MTF of ``img`` on the estimator's own grid (:class:`airr.mtf.MTFOnGrid`)."""
    from airr.mtf import mtf_on_grid

    return mtf_on_grid(img, pitch)


def _table(scene: SceneConfig, values: np.ndarray, make) -> list[MTFOnGrid]:
    from airr.reduced import render_midair_analytic

    out = []
    for v in values:
        a, c = make(v)
        img = render_midair_analytic(scene, a, c, 1.0, oversample=2).detach().numpy()
        out.append(_mtf(img, scene.pixel_pitch_mm))
    return out


def _loss_fn(log_grid: np.ndarray, table: list[MTFOnGrid], measured: MTFOnGrid, f_max: float):
    from airr.mtf import band_mask

    sel = band_mask(measured.frequencies, f_max)
    fq, mq = measured.frequencies[sel], measured.mtf[sel]
    curves = np.stack([t.at(fq) for t in table])  # (n_grid, n_f)

    def loss(x: float) -> float:
        x = min(max(float(x), log_grid[0]), log_grid[-1])
        k = int(np.clip(np.searchsorted(log_grid, x) - 1, 0, len(log_grid) - 2))
        t = (x - log_grid[k]) / (log_grid[k + 1] - log_grid[k])
        model = (1 - t) * curves[k] + t * curves[k + 1]
        return float(np.mean((model - mq) ** 2))

    return loss


def _capture(scene: SceneConfig, a: float, c: float, mu: float, spp: int, seed: int) -> np.ndarray:
    import warnings

    import torch

    from airr.render.api import render_midair
    from airr.scene import DisplayEdgeWarning

    with torch.no_grad(), warnings.catch_warnings():
        warnings.simplefilter("ignore", DisplayEdgeWarning)
        return render_midair(scene, a, c, mu, spp=spp, seed=seed).numpy().astype(np.float64)


def _noisy(img: np.ndarray, noise_std: float, rng: np.random.Generator) -> np.ndarray:
    if noise_std <= 0:
        return img
    step = float(np.percentile(img, 95) - np.percentile(img, 5))
    return img + rng.normal(0.0, noise_std * step, img.shape)


def run_stability(cfg: StabilityConfig, progress=print) -> tuple[list[dict], list[dict]]:
    """Runs both studies; returns (rows of :data:`INIT_COLUMNS`, rows of :data:`C_COLUMNS`)."""
    from scipy.optimize import minimize, minimize_scalar

    scene = SceneConfig(resolution=cfg.resolution, floating_distance_mm=cfg.floating_distance_mm).validate()
    pitch = scene.pixel_pitch_mm
    # --- a from an initial guess ------------------------------------------------------------
    a_grid = cfg.a * np.geomspace(cfg.a_table_ratios[0], cfg.a_table_ratios[1], cfg.a_table_points)
    a_grid = a_grid[a_grid > 2.5 * scene.k_lobes]
    progress(f"stability: tabulating the analytic MTF at {len(a_grid)} values of a")
    a_table = _table(scene, a_grid, lambda v: (float(v), cfg.c_mm))
    init_rows = []
    for spp in cfg.spps:
        for seed in range(cfg.seeds):
            clean = _capture(scene, cfg.a, cfg.c_mm, cfg.mu, spp, seed)
            for noise in cfg.noise_stds:
                img = _noisy(clean, noise, np.random.default_rng(1000 * seed + 7))
                loss = _loss_fn(np.log(a_grid), a_table, _mtf(img, pitch), cfg.f_max)
                for ratio in cfg.init_ratios:
                    x0 = math.log(cfg.a * ratio)
                    res = minimize(lambda x: loss(x[0]), [x0], method="Nelder-Mead",
                                   options={"xatol": 1e-4, "fatol": 1e-14, "initial_simplex": [[x0], [x0 + 0.05]]})
                    a_hat = math.exp(float(res.x[0]))
                    rel = a_hat / cfg.a - 1.0
                    init_rows.append({"study": "a_from_initial_guess", "spp": spp, "noise_std": noise, "seed": seed,
                                      "init_ratio": ratio, "a_true": cfg.a, "a0": cfg.a * ratio, "a_hat": a_hat,
                                      "rel_error": rel, "success": abs(rel) < cfg.success_tolerance,
                                      "loss": float(res.fun), "evaluations": int(res.nfev)})
        ok = np.mean([r["success"] for r in init_rows if r["spp"] == spp])
        progress(f"stability: a from initial guesses at {spp} spp: success rate {ok:.2f}")
    # --- c as it shrinks relative to the diffraction blur -----------------------------------
    blur = math.pi * scene.path_length_mm / cfg.a
    c_grid = np.geomspace(cfg.c_table_mm[0], cfg.c_table_mm[1], cfg.c_table_points)
    progress(f"stability: tabulating the analytic MTF at {len(c_grid)} values of c")
    c_table = _table(scene, c_grid, lambda v: (cfg.a, float(v)))
    lo, hi = math.log(c_grid[0]), math.log(c_grid[-1])
    c_rows = []
    for c_true in cfg.c_values_mm:
        for seed in range(cfg.seeds):
            clean = _capture(scene, cfg.a, c_true, cfg.mu, cfg.c_spp, seed)
            for noise in cfg.c_noise_stds:
                img = _noisy(clean, noise, np.random.default_rng(1000 * seed + 11))
                loss = _loss_fn(np.log(c_grid), c_table, _mtf(img, pitch), cfg.f_max)
                res = minimize_scalar(loss, bounds=(lo, hi), method="bounded", options={"xatol": 1e-4})
                c_hat = math.exp(float(res.x))
                c_rows.append({"study": "c_vs_diffraction_blur", "spp": cfg.c_spp, "noise_std": noise, "seed": seed,
                               "a": cfg.a, "c_true_mm": c_true, "c_hat_mm": c_hat, "rel_error": c_hat / c_true - 1.0,
                               "c_over_blur": c_true / blur, "blur_mm": blur, "loss": float(res.fun)})
        progress(f"stability: c = {c_true:g} mm (c / blur = {c_true / blur:.3g}) done")
    return init_rows, c_rows
