"""Differentiable AIRR renderer on Mitsuba 3 (issue 3)."""
from __future__ import annotations

from airr.render.variant import ensure_variant

__all__ = ["ensure_variant"]
