"""Compatibility name of :mod:`airr.scene`, where :class:`SceneConfig` and the scene's pure
geometry live (importable without Mitsuba). New code imports from :mod:`airr.scene`; the
Mitsuba scene dict is built by :mod:`airr.render.mitsuba_scene`.
"""
from __future__ import annotations

from airr.scene import *  # noqa: F401,F403
from airr.scene import __all__  # noqa: F401
