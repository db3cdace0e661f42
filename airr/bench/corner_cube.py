"""Throughput of the corner-cube ray simulation and of the ray-shift table lookups.

    python -m airr.bench.corner_cube                      # prints rays/s and samples/s
    python -m airr.bench.corner_cube record=out.json      # and writes them to out.json
    python -m airr.bench.corner_cube n_rays=100000 repeat=1

Each figure is the best of ``repeat`` runs (wall clock, one process, NumPy's threads).
"""
from __future__ import annotations

import json
import os
import platform
import time
from dataclasses import dataclass

import numpy as np

from airr._validate import number
from airr.bench.command import run_command
from airr.optics import RayShiftTable, simulate_ray_shift
from airr.optics.corner_cube import simulate_shift_magnitudes

PROG = "python -m airr.bench.corner_cube"


@dataclass
class CornerCubeSettings:
    """How many rays per call, how many runs each figure is the best of, and where to record."""

    n_rays: int = 1_000_000  #: rays per simulation call
    repeat: int = 3  #: runs per figure (the best is kept)
    record: str | None = None  #: also write the figures to this JSON file


def _best(fn, repeat: int) -> float:
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return min(times)


def main(argv: list[str] | None = None) -> int:
    """Prints the throughputs; ``argv`` (``key=value`` overrides) defaults to ``sys.argv[1:]``."""
    return run_command(PROG, CornerCubeSettings, _run, argv, check=_check, doc=__doc__)


def _check(s: CornerCubeSettings) -> None:
    """Refuses ``n_rays`` or ``repeat`` below 1."""
    for key in ("n_rays", "repeat"):
        number(key, getattr(s, key), ge=1, integer=True)


def _run(args: CornerCubeSettings) -> int:
    n = args.n_rays
    results: dict[str, float] = {}

    print(f"corner-cube simulation, {n:,} rays per call, best of {args.repeat}")
    for theta, phi, orientation in [(0.0, 0.0, "up"), (20.0, 10.0, "up"), (40.0, 0.0, "both")]:
        dt = _best(lambda: simulate_ray_shift(theta, phi, n_rays=n, seed=0, orientation=orientation), args.repeat)
        key = f"simulate_ray_shift theta={theta:g} phi={phi:g} {orientation}"
        results[key] = n / dt
        print(f"  {key:<48} {n / dt / 1e6:6.2f} M rays/s")
    rng = np.random.default_rng(0)
    dt = _best(lambda: simulate_shift_magnitudes(20.0, 10.0, n, rng, "both"), args.repeat)
    results["table path (|shift| only) theta=20 phi=10 both"] = n / dt
    print(f"  {'table path (|shift| only) theta=20 phi=10 both':<48} {n / dt / 1e6:6.2f} M rays/s")

    table = RayShiftTable.load()
    m = 1_000_000
    th, ph, u = rng.uniform(0, 50, m), rng.uniform(0, 360, m), rng.random(m)
    dt = _best(lambda: table.sample(th, ph, u), args.repeat)
    results["RayShiftTable.sample (NumPy)"] = m / dt
    print(f"\nray-shift table lookups, {m:,} per call")
    print(f"  {'RayShiftTable.sample (NumPy)':<48} {m / dt / 1e6:6.2f} M samples/s")
    try:
        import drjit as dr
        import mitsuba as mi

        from airr.render.variant import ensure_variant

        ensure_variant()
        a = [mi.Float(x.astype(np.float32)) + dr.opaque(mi.Float, 0.0) for x in (th, ph, u)]
        dr.eval(*a)
        dr.eval(table.sample_drjit(*a))  # compile once
        def run() -> None:
            out = table.sample_drjit(*a)
            dr.eval(out)
            dr.sync_thread()  # kernels launch asynchronously

        dt = _best(run, args.repeat)
        key = f"RayShiftTable.sample_drjit ({mi.variant()})"
        results[key] = m / dt
        print(f"  {key:<48} {m / dt / 1e6:6.2f} M samples/s")
    except Exception as exc:  # a machine without a working Dr.Jit backend still gets the rest
        print(f"  sample_drjit skipped: {exc}")

    if args.record:
        with open(args.record, "w", encoding="utf-8") as f:
            json.dump({"machine": platform.processor() or platform.machine(), "cpus": os.cpu_count(),
                       "numpy": np.__version__, "per_second": results}, f, indent=2)
        print(f"\nwrote {args.record}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
