"""airr: inverse rendering of AIRR (aerial imaging by retro-reflection) displays.

Conventions (frames, units, the meaning of a, c and mu) are stated once, in DESIGN.md and in
the docstrings of :mod:`airr.optics` and :mod:`airr.render.scene`; lengths are in mm and
angles in degrees at the public edges, radians inside.
"""
from __future__ import annotations

__version__ = "0.1.0"

from airr.mtf import (
    EdgeGeometry,
    EdgeROI,
    MTFResult,
    SurrogateMTF,
    SurrogateMTFModule,
    find_edge_roi,
    mtf_difference,
    read_image,
    slanted_edge_mtf,
    surrogate_mtf,
)
from airr.optics import RayShiftTable, simulate_ray_shift
from airr.render import (
    AIRRRenderer,
    SceneConfig,
    ensure_variant,
    luminance_ratio,
    render_midair,
    render_source,
    source_texel_grid,
)

__all__ = [
    "AIRRRenderer",
    "EdgeGeometry",
    "EdgeROI",
    "MTFResult",
    "RayShiftTable",
    "SceneConfig",
    "SurrogateMTF",
    "SurrogateMTFModule",
    "__version__",
    "ensure_variant",
    "find_edge_roi",
    "luminance_ratio",
    "mtf_difference",
    "read_image",
    "render_midair",
    "render_source",
    "simulate_ray_shift",
    "slanted_edge_mtf",
    "source_texel_grid",
    "surrogate_mtf",
]
