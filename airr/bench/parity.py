"""Renderer against reduced model at 0 degrees, image by image, within Monte Carlo noise.

Run:

    python -m airr.bench.parity                      # 16 seeds x 2048 spp per case
    python -m airr.bench.parity seeds=8 spp=1024

For each case (the fit's scene: 64 px over 12.8 mm, d_rr = 400 mm, L = 50 mm; airr-synth's:
the same at 128 px and L = 50 / 250 mm) it prints the statistics of
:func:`airr.render.parity.parity_statistics` for the reduced model as it is ("per-pixel
gain") and with the normal-incidence factor R_bs T_bs mu (2/3) (1 - F0)² in place of the
per-pixel gain ("A0 = 2/3", the model before the gain map), on the same renders. Nothing is
asserted (tests/reduced/test_against_renderer.py does that).
"""
from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np
import torch

from airr._validate import number
from airr.bench.command import run_command
from airr.reduced import render_midair_analytic
from airr.reduced.gain import retro_gain_map
from airr.reduced.otf import luminance_factor
from airr.render.parity import parity_statistics
from airr.render.api import render_midair
from airr.scene import SceneConfig

FIT = dict(retroreflector_distance_mm=400.0, image_size_mm=12.8, resolution=64, source_texture_resolution=4096)
SYNTH = dict(FIT, resolution=128)
#: (label, scene fields, a, c_mm, mu); c a / (pi R) = 0.18 is the weak-shift regime.
CASES = [
    ("fit, a 1400, c 0.5", dict(FIT, floating_distance_mm=50.0), 1400.0, 0.5, 0.85),
    ("fit, a 1400, c 0.18 (weak), blur 0.2", dict(FIT, floating_distance_mm=50.0, edge_blur_mm=0.2), 1400.0, 0.18, 0.85),
    ("fit, a 600, c 0.3", dict(FIT, floating_distance_mm=50.0), 600.0, 0.3, 0.8),
    ("synth, L 50, a 1400, c 0.5", dict(SYNTH, floating_distance_mm=50.0), 1400.0, 0.5, 0.85),
    ("synth, L 250, a 1400, c 0.5", dict(SYNTH, floating_distance_mm=250.0), 1400.0, 0.5, 0.85),
]


PROG = "python -m airr.bench.parity"


@dataclass
class ParitySettings:
    """Each case is rendered at ``seeds`` seeds of ``spp`` samples per pixel."""

    seeds: int = 16
    spp: int = 2048


def check(s: ParitySettings) -> None:
    """Refuses what :func:`~airr.render.parity.parity_statistics` or the renderer would, before rendering."""
    number("seeds", s.seeds, ge=5, integer=True, unit="the statistics need 5 seeds at least")
    number("spp", s.spp, ge=1, integer=True)


def main(argv: list[str] | None = None) -> int:
    """Prints the statistics; ``argv`` (``key=value`` overrides) defaults to ``sys.argv[1:]``."""
    return run_command(PROG, ParitySettings, _run, argv, check=check, doc=__doc__)


def _run(args: ParitySettings) -> int:
    for label, fields, a, c, mu in CASES:
        scene = SceneConfig(**fields)
        t0 = time.perf_counter()
        renders = np.stack(
            [render_midair(scene, a, c, mu, spp=args.spp, seed=1000 + k).numpy().astype(np.float64) for k in range(args.seeds)]
        )
        wall = time.perf_counter() - t0
        model = render_midair_analytic(scene, torch.tensor(a, dtype=torch.float64), c, mu).numpy()
        old = model / retro_gain_map(scene, mu, dtype=torch.float64).numpy() * luminance_factor(scene, mu)
        print(f"{label}  ({args.seeds} x {args.spp} spp, {wall:.0f} s)")
        for name, img in (("A0 = 2/3", old), ("per-pixel gain", model)):
            r = parity_statistics(renders, img, scene, wall_time_s=wall, spp=args.spp)
            print(f"  {name:15s} {r.summary()}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
