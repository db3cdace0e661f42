"""Retroreflector optics core: corner-cube ray simulation, ray-shift tables, the sinc²
diffraction lobe and the GGX rough-dielectric surface term (DESIGN.md section 2)."""
from __future__ import annotations

__all__: list[str] = []
