"""Differentiable AIRR renderer on Mitsuba 3 (issue 3).

Importing this package sets the Mitsuba variant (:func:`ensure_variant`: a variant set
before the import, else ``AIRR_VARIANT``, else CUDA where usable, else LLVM); the
``airr_retroreflector`` BSDF and the ``airr`` integrator register on first render
(:mod:`airr.render.mitsuba_scene`).

Around the renders: :func:`luminance_ratio` / :func:`bright_mask` (Eq. 8 over a defined bright
region, :mod:`airr.render.luminance`) and :func:`source_texel_grid` (where a source image's
texels sit in the mid-air image plane, :mod:`airr.render.source_grid`).
"""
from __future__ import annotations

from airr.render.variant import ensure_variant

ensure_variant()

from airr.render.scene import MAX_OBSERVATION_ANGLE_DEG, SceneConfig
from airr.render.api import render_midair, render_source
from airr.render.module import AIRRRenderer
from airr.render.luminance import DEFAULT_MARGIN_MM, bright_mask, luminance_ratio
from airr.render.source_grid import SourceTexelGrid, cell_centres_mm, source_texel_grid

__all__ = [
    "AIRRRenderer",
    "DEFAULT_MARGIN_MM",
    "MAX_OBSERVATION_ANGLE_DEG",
    "SceneConfig",
    "SourceTexelGrid",
    "bright_mask",
    "cell_centres_mm",
    "ensure_variant",
    "luminance_ratio",
    "render_midair",
    "render_source",
    "source_texel_grid",
]
