"""Differentiable AIRR renderer on Mitsuba 3 (issue 3).

Importing this package sets the Mitsuba variant (:func:`ensure_variant`: a variant set
before the import, else ``AIRR_VARIANT``, else CUDA where usable, else LLVM); the
``airr_retroreflector`` BSDF and the ``airr`` integrator register on first render
(:mod:`airr.render.mitsuba_scene`).
"""
from __future__ import annotations

from airr.render.variant import ensure_variant

ensure_variant()

from airr.render.scene import MAX_OBSERVATION_ANGLE_DEG, SceneConfig
from airr.render.api import render_midair, render_source
from airr.render.module import AIRRRenderer

__all__ = [
    "AIRRRenderer",
    "MAX_OBSERVATION_ANGLE_DEG",
    "SceneConfig",
    "ensure_variant",
    "render_midair",
    "render_source",
]
