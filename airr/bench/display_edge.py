"""Gradient bias at the source display's edge, as a function of a and the display size.

The display edge is a visibility discontinuity: reparameterised sampling differentiates the
image through ray directions and positions, not through such an edge, so when the truncated
sinc² lobe carries paths across it the attached gradient d loss / d a misses a boundary
term. This prints |AD - FD| / |FD| for a fixed image loss (MSE to a reference render) with
central finite differences on the same seed, beside the lobe's reach and the display margin
(render_midair warns when reach > margin).

    python -m airr.bench.display_edge [spp=256] [floating_distance_mm=250]
"""
from __future__ import annotations

import time
from dataclasses import dataclass

from airr.bench.command import run_command
from airr.render.diagnostics import display_edge_gradient_check
from airr.scene import SceneConfig

PROG = "python -m airr.bench.display_edge"


@dataclass
class DisplayEdgeSettings:
    """The scene of the check: ``spp`` per pixel at floating distance ``floating_distance_mm``."""

    spp: int = 256
    floating_distance_mm: float = 250.0


def main(argv: list[str] | None = None) -> int:
    """Prints the table; ``argv`` (``key=value`` overrides) defaults to ``sys.argv[1:]``."""
    return run_command(PROG, DisplayEdgeSettings, _run, argv, doc=__doc__)


def _run(args: DisplayEdgeSettings) -> None:
    base = SceneConfig(image_size_mm=3.2, resolution=32, spp=args.spp, floating_distance_mm=args.floating_distance_mm)
    print(f"# gradient bias at the display edge: L = {base.floating_distance_mm:g} mm, R = {base.path_length_mm:g} mm, "
          f"K = {base.k_lobes:g}, {base.resolution}^2 px, {args.spp} spp")
    print(f"{'display_mm':>10} {'a':>6} {'reach_mm':>9} {'margin_mm':>9} {'warned':>6} {'AD':>11} {'FD':>11} {'bias':>7}")
    t0 = time.perf_counter()
    for display in (8.0, 16.0, 32.0, 64.0, 120.0):
        for a in (150.0, 300.0, 600.0, 1200.0):
            r = display_edge_gradient_check(base.replace(display_size_mm=display), a)
            print(
                f"{display:10.0f} {a:6.0f} {r.reach_mm:9.1f} {r.margin_mm:9.1f} {str(r.warned):>6} "
                f"{r.attached:11.4e} {r.finite_difference:11.4e} {r.bias:7.1%}"
            )
    print(f"# {time.perf_counter() - t0:.1f} s on this machine")


if __name__ == "__main__":
    raise SystemExit(main())
