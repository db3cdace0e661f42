"""airr: inverse rendering of AIRR (aerial imaging by retro-reflection) displays.

Conventions (frames, units, the meaning of a, c and mu) are stated once, in DESIGN.md and in
the docstrings of :mod:`airr.optics` and :mod:`airr.render.scene`; lengths are in mm and
angles in degrees at the public edges, radians inside.
"""
from __future__ import annotations

__version__ = "0.1.0"

from airr.render import (
    AIRRRenderer,
    SceneConfig,
    ensure_variant,
    render_midair,
    render_source,
)

__all__ = [
    "AIRRRenderer",
    "SceneConfig",
    "__version__",
    "ensure_variant",
    "render_midair",
    "render_source",
]
