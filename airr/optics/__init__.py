"""Retroreflector optics core: corner-cube ray simulation, ray-shift tables, the sinc²
diffraction lobe and the GGX rough-dielectric surface term (DESIGN.md section 2)."""
from __future__ import annotations

__all__: list[str] = []

from airr.optics.diffraction import (  # noqa: E402  (sinc² diffraction lobe)
    DEFAULT_K_LOBES,
    Sinc2Sampler,
    deviation_pdf,
    get_sampler,
    sample_deviation,
    sinc2_cdf,
    sinc2_pdf,
    subaperture_orientation_drjit,
    subaperture_orientations_rad,
)

__all__ += [
    "DEFAULT_K_LOBES",
    "Sinc2Sampler",
    "deviation_pdf",
    "get_sampler",
    "sample_deviation",
    "sinc2_cdf",
    "sinc2_pdf",
    "subaperture_orientation_drjit",
    "subaperture_orientations_rad",
]

from airr.optics.surface import (  # noqa: E402  (GGX rough-dielectric surface term f_R)
    DEFAULT_ETA,
    eval_surface_reflection,
    fresnel_dielectric,
    fresnel_dielectric_numpy,
    pdf_surface_reflection,
    pdf_surface_reflection_numpy,
    sample_surface_reflection,
    surface_reflection_numpy,
)

__all__ += [
    "DEFAULT_ETA",
    "eval_surface_reflection",
    "fresnel_dielectric",
    "fresnel_dielectric_numpy",
    "pdf_surface_reflection",
    "pdf_surface_reflection_numpy",
    "sample_surface_reflection",
    "surface_reflection_numpy",
]
