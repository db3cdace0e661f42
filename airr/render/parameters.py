"""Compatibility name of :mod:`airr.optics.parameters` (:class:`RetroreflectorParameters`,
plain torch, importable without Mitsuba)."""
from __future__ import annotations

from airr.optics.parameters import RetroreflectorParameters

__all__ = ["RetroreflectorParameters"]
