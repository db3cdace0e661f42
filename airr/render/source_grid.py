"""Compatibility name of the source texel grid, which lives in :mod:`airr.scene`
(:class:`~airr.scene.SourceTexelGrid`, :func:`~airr.scene.cell_centres_mm`,
:func:`~airr.scene.source_texel_grid`; importable without Mitsuba).
"""
from __future__ import annotations

from airr.scene import SourceTexelGrid, cell_centres_mm, source_texel_grid

__all__ = ["SourceTexelGrid", "cell_centres_mm", "source_texel_grid"]
