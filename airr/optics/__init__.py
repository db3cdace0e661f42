"""Retroreflector optics core: corner-cube ray simulation, ray-shift tables, the sinc²
diffraction lobe and the GGX rough-dielectric surface term (DESIGN.md section 2)."""
from __future__ import annotations

from airr.optics.corner_cube import RayShiftResult, incident_direction, simulate_ray_shift
from airr.optics.ray_shift_table import RayShiftTable, default_table_path

__all__: list[str] = []
__all__ += ["RayShiftResult", "RayShiftTable", "default_table_path", "incident_direction", "simulate_ray_shift"]
