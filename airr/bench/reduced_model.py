"""Timing (and, with accuracy=true, sampling error) of the reduced model at the default scene.

    python -m airr.bench.reduced_model                  # forward, forward+backward (128x128)
    python -m airr.bench.reduced_model accuracy=true    # error of the automatic oversampling
    python -m airr.bench.reduced_model threads=2        # torch's intra-op threads

Prints the figures; nothing is asserted (tests/reduced does that).
"""
from __future__ import annotations

import os
import platform
import time
from dataclasses import dataclass

import torch

from airr.bench.command import run_command
from airr.reduced import auto_oversample, psf_reach_mm, render_midair_analytic
from airr.scene import SceneConfig

PROG = "python -m airr.bench.reduced_model"


@dataclass
class ReducedModelSettings:
    """``repeats`` timed calls each (best of); ``accuracy`` adds the sampling error."""

    repeats: int = 5
    accuracy: bool = False  #: also print the sampling error
    threads: int | None = None  #: torch intra-op threads (null: torch's default)


def _best_of(fn, repeats: int) -> tuple[float, float]:
    """Best wall time and best process CPU time (all threads) of ``fn``, in seconds.

    On a shared machine the wall time includes waiting for the CPU; the CPU time does not.
    """
    fn()  # warm-up: caches (source texture, shift table), thread pools
    wall = cpu = float("inf")
    for _ in range(repeats):
        w0, c0 = time.perf_counter(), time.process_time()
        fn()
        wall = min(wall, time.perf_counter() - w0)
        cpu = min(cpu, time.process_time() - c0)
    return wall, cpu


def bench_timing(repeats: int) -> None:
    scene = SceneConfig()
    a0, c0, mu0 = 600.0, 0.2, 0.8
    os_auto = auto_oversample(scene, psf_reach_mm(scene, a0, c0))
    print(
        f"torch {torch.__version__}, {torch.get_num_threads()} threads, {platform.processor() or platform.machine()}"
    )
    print(
        f"default scene: {scene.resolution}x{scene.resolution}, R = {scene.path_length_mm} mm, "
        f"a = {a0}, c = {c0} mm, mu = {mu0}, oversample (auto) = {os_auto}"
    )

    def forward() -> None:
        with torch.no_grad():
            render_midair_analytic(scene, a0, c0, mu0)

    a = torch.tensor(a0, requires_grad=True)
    c = torch.tensor(c0, requires_grad=True)
    mu = torch.tensor(mu0, requires_grad=True)

    def forward_backward() -> None:
        img = render_midair_analytic(scene, a, c, mu)
        img.square().mean().backward()

    if hasattr(os, "getloadavg"):
        print(f"load average: {os.getloadavg()[0]:.2f} on {os.cpu_count()} cores")
    for name, fn in (("forward", forward), ("forward+backward", forward_backward)):
        wall, cpu = _best_of(fn, repeats)
        print(
            f"{name + ':':18s} {1e3 * wall:8.1f} ms wall, {1e3 * cpu:8.1f} ms CPU (best of {repeats})"
        )


def bench_accuracy() -> None:
    f64 = torch.float64
    cases = {
        "default (a=600, c=0.2)": (SceneConfig(), 600.0, 0.2, 8),
        "a=3000, c=0.2": (SceneConfig(), 3000.0, 0.2, 16),
        "diffraction off, c=0.2": (SceneConfig(diffraction=False), 600.0, 0.2, 16),
        "diffraction off, c=1.0": (SceneConfig(diffraction=False), 600.0, 1.0, 16),
    }
    print("max|err| / max(image) and rms / max against the reference oversampling (float64)")
    for name, (scene, a, c, os_ref) in cases.items():
        ref = render_midair_analytic(scene, torch.tensor(a, dtype=f64), c, 1.0, oversample=os_ref)
        auto = auto_oversample(scene, psf_reach_mm(scene, a, c))
        for os_ in sorted({1, 2, 4, auto}):
            img = render_midair_analytic(scene, torch.tensor(a, dtype=f64), c, 1.0, oversample=os_)
            err = (img - ref).abs()
            tag = " (auto)" if os_ == auto else ""
            print(
                f"  {name:24s} os={os_}{tag:7s} vs os={os_ref}: max {float(err.max() / ref.max()):.1e}"
                f"  rms {float(err.square().mean().sqrt() / ref.max()):.1e}"
            )
        img32 = render_midair_analytic(scene, torch.tensor(a), c, 1.0)
        img64 = render_midair_analytic(scene, torch.tensor(a, dtype=f64), c, 1.0)
        print(f"  {name:24s} float32 vs float64 (auto): max {float((img32 - img64).abs().max() / img64.max()):.1e}")


def main(argv: list[str] | None = None) -> int:
    """Prints the figures; ``argv`` (``key=value`` overrides) defaults to ``sys.argv[1:]``."""
    return run_command(PROG, ReducedModelSettings, _run, argv, doc=__doc__)


def _run(args: ReducedModelSettings) -> None:
    if args.threads:
        torch.set_num_threads(args.threads)
    bench_timing(args.repeats)
    if args.accuracy:
        bench_accuracy()


if __name__ == "__main__":
    raise SystemExit(main())
