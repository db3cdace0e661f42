"""Image-level fit of (c, mu) and (a, c, mu) with the reduced model on averaged renders.

Run:

    python -m airr.bench.parity_fit                 # 12 seeds x 1280 spp
    python -m airr.bench.parity_fit seeds=16 spp=2048

The weak-shift case of the fit's scene (64² px over 12.8 mm, d_rr = 400 mm, L = 50 mm,
4096-texel source, 0.2 mm source blur; a 1400, c 0.18 mm, mu 0.85: c a / (pi R) = 0.18,
where a small image mismatch moves c far) is rendered at several seeds and averaged; the
reduced model is fitted to the mean by weighted least squares (scipy), each pixel weighted
by the seeds' standard error pooled over 9 rows along the near-vertical edge (per-pixel
sample variances of few seeds bias a weighted fit). It prints the estimates, their standard
errors (from the Jacobian) and chi2/dof for the model with the normal-incidence gain
R T mu (2/3) (1 - F0)² and with the per-pixel gain (airr.reduced.gain). Nothing is asserted.
"""
from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np
import torch
from scipy.ndimage import uniform_filter1d
from scipy.optimize import least_squares

from airr._validate import number
from airr.bench.command import run_command
from airr.reduced import render_midair_analytic
from airr.reduced.gain import retro_gain_map
from airr.reduced.otf import luminance_factor
from airr.render.api import render_midair
from airr.scene import SceneConfig

SCENE = SceneConfig(floating_distance_mm=50.0, retroreflector_distance_mm=400.0, resolution=64, image_size_mm=12.8,
                    source_texture_resolution=4096, edge_blur_mm=0.2)
TRUTH = (1400.0, 0.18, 0.85)


PROG = "python -m airr.bench.parity_fit"


@dataclass
class ParityFitSettings:
    """The weak-shift case is rendered at ``seeds`` seeds of ``spp`` samples per pixel."""

    seeds: int = 12
    spp: int = 1280


def check(s: ParityFitSettings) -> None:
    """Refuses settings the weights cannot be made from, before rendering."""
    number("seeds", s.seeds, ge=2, integer=True, unit="the weights are the seeds' standard error")
    number("spp", s.spp, ge=1, integer=True)


def main(argv: list[str] | None = None) -> int:
    """Prints the fits; ``argv`` (``key=value`` overrides) defaults to ``sys.argv[1:]``."""
    return run_command(PROG, ParityFitSettings, _run, argv, check=check, doc=__doc__)


def _run(args: ParityFitSettings) -> int:
    a0, c0, mu0 = TRUTH
    t0 = time.perf_counter()
    imgs = np.stack([render_midair(SCENE, a0, c0, mu0, spp=args.spp, seed=5000 + k).numpy().astype(np.float64)
                     for k in range(args.seeds)])
    print(f"{args.seeds} x {args.spp} spp renders: {time.perf_counter() - t0:.0f} s")
    mean = imgs.mean(0)
    var = imgs.var(0, ddof=1) / args.seeds
    se = np.sqrt(uniform_filter1d(var, 9, axis=0, mode="nearest"))
    normal = luminance_factor(SCENE, 1.0) / retro_gain_map(SCENE, 1.0, dtype=torch.float64).numpy()
    for name, factor in (("A0 = 2/3", normal), ("per-pixel gain", 1.0)):
        def residual(x: np.ndarray) -> np.ndarray:
            a, c, mu = np.exp(x)
            img = render_midair_analytic(SCENE, torch.tensor(a, dtype=torch.float64), c, min(mu, 1.0), oversample=4)
            return ((img.numpy() * factor - mean) / se).ravel()

        for free in ("c, mu", "a, c, mu"):
            if free == "c, mu":
                r = least_squares(lambda y: residual(np.array([np.log(a0), *y])), [np.log(c0), np.log(mu0)],
                                  diff_step=1e-4)
                (c, mu), a = np.exp(r.x), a0
            else:
                r = least_squares(residual, np.log(np.array(TRUTH)), diff_step=1e-4)
                a, c, mu = np.exp(r.x)
            cov = np.linalg.inv(r.jac.T @ r.jac)
            print(f"  {name:15s} free {free:8s}: a {a:7.1f}  c {c:.4f} ({c / c0 - 1:+.1%} +- "
                  f"{np.sqrt(cov[-2, -2]):.1%})  mu {mu:.5f}  chi2/dof {np.mean(r.fun ** 2):.3f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
