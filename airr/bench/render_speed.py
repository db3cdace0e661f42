"""Renderer speed and memory: primal render, gradient pass, peak memory.

    python -m airr.bench.render_speed [resolution=128] [spp=64] [repeats=5]

Prints, after warm-up (kernel compilation excluded), the median primal render time, the
median time of a gradient pass (forward with the AD graph + backward to a, c_mm, mu) and
its ratio to the primal, and the process's peak resident memory after the primal and after
the gradient passes. Targets (128 x 128 at 64 spp on a 2-core CPU): primal < 0.3 s,
gradient pass <= 3x the primal.
"""
from __future__ import annotations

import resource
import statistics
import time
from dataclasses import dataclass

import torch

import airr
from airr.bench.command import run_command

PROG = "python -m airr.bench.render_speed"


@dataclass
class RenderSpeedSettings:
    """The scene timed: ``resolution`` x ``resolution`` px at ``spp``, ``repeats`` interleaved calls."""

    resolution: int = 128
    spp: int = 64
    repeats: int = 5
    angle: float = 0.0  #: observation angle (deg)
    floating_distance_mm: float = 100.0


def _peak_rss_mb() -> float:
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0


def main(argv: list[str] | None = None) -> int:
    """Prints the figures; ``argv`` (``key=value`` overrides) defaults to ``sys.argv[1:]``."""
    return run_command(PROG, RenderSpeedSettings, _run, argv, doc=__doc__)


def _run(args: RenderSpeedSettings) -> None:
    scene = airr.SceneConfig(
        resolution=args.resolution,
        spp=args.spp,
        observation_angle_deg=args.angle,
        floating_distance_mm=args.floating_distance_mm,
    )
    a, c, mu = 600.0, 0.3, 0.8

    def primal() -> None:
        airr.render_midair(scene, a, c, mu)

    def gradient() -> None:
        p = [torch.tensor(v, requires_grad=True) for v in (a, c, mu)]
        airr.render_midair(scene, *p).mean().backward()

    for f in (primal, primal, gradient, gradient):  # warm-up: compile and cache kernels
        f()
    rss_before = _peak_rss_mb()
    times = {"primal": [], "gradient": []}
    for _ in range(args.repeats):  # interleaved, so load changes hit both alike
        for name, f in (("primal", primal), ("gradient", gradient)):
            t = time.perf_counter()
            f()
            times[name].append(time.perf_counter() - t)
    tp, tg = statistics.median(times["primal"]), statistics.median(times["gradient"])
    print(f"# airr render benchmark: {args.resolution}x{args.resolution} px, {args.spp} spp, "
          f"angle {args.angle:g} deg, L {args.floating_distance_mm:g} mm, variant {airr.ensure_variant()}, torch threads {torch.get_num_threads()}")
    print(f"primal render        : {tp:.3f} s (median of {args.repeats}; min {min(times['primal']):.3f})")
    print(f"gradient pass        : {tg:.3f} s (median; min {min(times['gradient']):.3f})")
    print(f"gradient / primal    : {tg / tp:.2f}x")
    print(f"peak RSS (process)   : {rss_before:.0f} MB after warm-up, {_peak_rss_mb():.0f} MB after the gradient passes")


if __name__ == "__main__":
    raise SystemExit(main())
