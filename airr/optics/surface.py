"""The surface term f_R of the retroreflector sheet (docs/design-notes.md, section 2, "Surface f_R").

Reflection at the sheet's rough transparent coating: the microfacet model of Walter et al.
(2007, "Microfacet models for refraction through rough surfaces") with the GGX distribution,
the separable Smith shadowing-masking term, isotropic roughness ``alpha`` and the unpolarised
dielectric Fresnel term at the relative index ``eta`` (sheet/air, default 1.49). Only the
reflection lobe is modelled here; light that enters the sheet is the retro path.

Convention (shared by every function here): directions are unit vectors in the local
shading frame, ``z`` = macro-surface normal, and both ``wi`` and ``wo`` point *away* from
the surface. The functions return what Mitsuba's ``BSDF.eval`` returns,
``f_R(wi, wo) · cos θ_o``, which is

    f_R cos θ_o = F(wi·m) D(m) G1(wi, m) G1(wo, m) / (4 cos θ_i),   m = (wi + wo)/|wi + wo|,

and zero unless both directions lie in the upper hemisphere (``cos θ > 0``). With

    D(m)     = α² / (π cos⁴θ_m (α² + tan²θ_m)²)            (GGX, m in the upper hemisphere)
    G1(v, m) = 2 / (1 + sqrt(1 + α² tan²θ_v)),  0 if (v·m)(v·n) <= 0
    F(c)     = ½ (g - c)²/(g + c)² · (1 + (c(g + c) - 1)²/(c(g - c) + 1)²),  g² = η² - 1 + c²

this is exactly the reflection component of Mitsuba's ``roughdielectric`` with
``distribution='ggx'``, ``alpha``, ``int_ior=eta``, ``ext_ior=1`` (tested).

Sampling draws the visible normal ``m`` of GGX (Heitz 2018, through
``mi.MicrofacetDistribution``) and reflects ``wi`` about it. Its solid-angle density is

    pdf(wo) = G1(wi, m) max(0, wi·m) D(m) / cos θ_i · 1 / (4 wo·m),

with no Fresnel factor: this is the density of a BSDF whose only lobe is the reflection
(Mitsuba's ``roughdielectric`` pdf equals it when its context enables only the reflection
component, and is ``F`` times it otherwise). The sample weight ``eval / pdf`` equals
``F(wi·m) G1(wo, m)``. Samples that leave below the horizon get ``weight = pdf = 0``.

The Dr.Jit functions run inside the BSDF on ``mi.Vector3f``/``mi.Float`` and are
differentiable where ``alpha`` or ``eta`` are AD variables (denominators of inactive lanes
are made safe so that no NaN reaches a gradient). :func:`surface_reflection_numpy` is an
independent float64 implementation of the same equations, for tests.
"""
from __future__ import annotations

import math
from typing import Any

import numpy as np

from airr._validate import is_number

__all__ = [
    "DEFAULT_ETA",
    "eval_surface_reflection",
    "fresnel_dielectric",
    "fresnel_dielectric_numpy",
    "pdf_surface_reflection",
    "pdf_surface_reflection_numpy",
    "sample_surface_reflection",
    "surface_reflection_numpy",
]

DEFAULT_ETA: float = 1.49
"""Relative index of the sheet's coating over air (PMMA/acrylic, n ≈ 1.49 in the visible)."""


# ----------------------------------------------------------------------------------------
# Validation (plain Python numbers only; Dr.Jit arrays are trusted, checking them would
# force an evaluation inside the BSDF)
# ----------------------------------------------------------------------------------------


def _check_above(api: str, name: str, what: str, value: Any, bound: float) -> Any:
    """Refuses NaN, infinite and values <= bound (plain numbers and NumPy arrays; Dr.Jit
    arrays pass unchecked, since checking them would force an evaluation)."""
    message = f"{api}: {name!r} ({what}) must be finite and > {bound:g}, got {value!r}."
    if is_number(value):
        v = float(value)
        if not (v > bound) or not math.isfinite(v):
            raise ValueError(message)
        return v
    if isinstance(value, np.ndarray):
        if not np.all(np.isfinite(value)) or not np.all(value > bound):
            raise ValueError(message)
    return value


def _check_alpha(api: str, alpha: Any) -> Any:
    return _check_above(api, "alpha", "GGX roughness", alpha, 0.0)


def _check_eta(api: str, eta: Any) -> Any:
    return _check_above(api, "eta", "relative index, sheet/air", eta, 1.0)


def _mi() -> Any:
    from airr.optics._mitsuba import mitsuba_in_variant

    return mitsuba_in_variant("airr.optics.surface")[0]


# ----------------------------------------------------------------------------------------
# Dr.Jit: the terms of the model
# ----------------------------------------------------------------------------------------


def fresnel_dielectric(cos_theta_i: Any, eta: Any = DEFAULT_ETA) -> tuple[Any, Any]:
    """Unpolarised Fresnel reflectance of a dielectric interface (wraps ``mi.fresnel``).

    Args:
        cos_theta_i: ``mi.Float``, cosine between the incident direction (pointing away
            from the interface) and the normal; > 0 from the outside (air), < 0 from inside.
        eta: relative index inside/outside (sheet/air): a Python float > 1 (checked) or an
            ``mi.Float`` (may be an AD variable).

    Returns:
        ``(F, cos_theta_t)``: ``mi.Float`` reflectance in ``[0, 1]`` (1 under total
        internal reflection) and the cosine of the refracted direction, with Mitsuba's sign
        convention (opposite to ``cos_theta_i``: the refracted ray leaves on the other side).

    Raises:
        ValueError: for a Python ``eta`` that is not finite and > 1.
    """
    mi = _mi()
    eta = _check_eta("airr.optics.fresnel_dielectric()", eta)
    cos_theta_i = cos_theta_i if isinstance(cos_theta_i, mi.Float) else mi.Float(cos_theta_i)
    f, cos_theta_t, _, _ = mi.fresnel(cos_theta_i, eta)
    return f, cos_theta_t


def _ggx_d(dr: Any, m: Any, alpha: Any) -> Any:
    """GGX normal distribution D(m) per steradian, 0 for m in the lower hemisphere."""
    inv_a2 = 1.0 / (alpha * alpha)
    denom = dr.square(m.z) + (dr.square(m.x) + dr.square(m.y)) * inv_a2
    return dr.select(m.z > 0.0, inv_a2 / (math.pi * dr.square(denom)), 0.0)


def _smith_g1(dr: Any, v: Any, m: Any, alpha: Any) -> Any:
    """Smith G1 with the GGX Lambda, ``2 / (1 + sqrt(1 + α² tan²θ_v))``."""
    cos2 = dr.square(v.z)
    sin2 = dr.square(v.x) + dr.square(v.y)
    positive = cos2 > 0.0
    tan2_a2 = alpha * alpha * sin2 / dr.select(positive, cos2, 1.0)
    g1 = 2.0 / (1.0 + dr.sqrt(1.0 + tan2_a2))
    g1 = dr.select(sin2 == 0.0, 1.0, g1)
    return dr.select(positive & (dr.dot(v, m) * v.z > 0.0), g1, 0.0)


def _half_vector(dr: Any, mi: Any, wi: Any, wo: Any, active: Any) -> Any:
    h = wi + wo
    norm2 = dr.squared_norm(h)
    return dr.select(active & (norm2 > 0.0), h * dr.rsqrt(dr.select(norm2 > 0.0, norm2, 1.0)),
                     mi.Vector3f(0.0, 0.0, 1.0))


def eval_surface_reflection(wi: Any, wo: Any, alpha: Any, eta: Any = DEFAULT_ETA) -> Any:
    """``f_R(wi, wo) · cos θ_o`` of the GGX rough-dielectric reflection (what ``BSDF.eval``
    returns); conventions in the module docstring.

    Args:
        wi, wo: ``mi.Vector3f`` unit directions in the local shading frame, both pointing
            away from the surface.
        alpha: GGX roughness, Python float > 0 (checked) or ``mi.Float`` (AD allowed).
        eta: relative index sheet/air, Python float > 1 (checked) or ``mi.Float``.

    Returns:
        ``mi.Float`` (per sr), 0 where ``cos θ_i <= 0`` or ``cos θ_o <= 0``.

    Raises:
        ValueError: for a Python ``alpha`` not > 0 or ``eta`` not > 1 (or NaN).
    """
    import drjit as dr

    mi = _mi()
    api = "airr.optics.eval_surface_reflection()"
    alpha, eta = _check_alpha(api, alpha), _check_eta(api, eta)
    cos_i, cos_o = wi.z, wo.z
    active = (cos_i > 0.0) & (cos_o > 0.0)
    m = _half_vector(dr, mi, wi, wo, active)
    d = _ggx_d(dr, m, alpha)
    g = _smith_g1(dr, wi, m, alpha) * _smith_g1(dr, wo, m, alpha)
    f, _ = fresnel_dielectric(dr.dot(wi, m), eta)
    value = f * d * g / (4.0 * dr.select(active, cos_i, 1.0))
    return dr.select(active, value, 0.0)


def pdf_surface_reflection(wi: Any, wo: Any, alpha: Any, eta: Any = DEFAULT_ETA) -> Any:
    """Solid-angle density of :func:`sample_surface_reflection` at ``wo``.

    ``G1(wi, m) (wi·m) D(m) / cos θ_i / (4 wo·m)``, without a Fresnel factor (see the
    module docstring). It does not depend on ``eta``; the argument keeps the signature
    uniform with :func:`eval_surface_reflection`.

    Args:
        wi, wo: ``mi.Vector3f`` unit directions, local frame, pointing away.
        alpha: GGX roughness, Python float > 0 (checked) or ``mi.Float``.
        eta: relative index (unused; checked if a Python float).

    Returns:
        ``mi.Float`` (1/sr), 0 outside the upper hemisphere.

    Raises:
        ValueError: for a Python ``alpha`` not > 0 or ``eta`` not > 1 (or NaN).
    """
    import drjit as dr

    mi = _mi()
    api = "airr.optics.pdf_surface_reflection()"
    alpha = _check_alpha(api, alpha)
    _check_eta(api, eta)
    cos_i, cos_o = wi.z, wo.z
    active = (cos_i > 0.0) & (cos_o > 0.0)
    m = _half_vector(dr, mi, wi, wo, active)
    wi_m = dr.dot(wi, m)
    active &= wi_m > 0.0
    d_visible = _smith_g1(dr, wi, m, alpha) * wi_m * _ggx_d(dr, m, alpha) / dr.select(
        active, cos_i, 1.0
    )
    pdf = d_visible / (4.0 * dr.select(active, dr.dot(wo, m), 1.0))
    return dr.select(active, pdf, 0.0)


def sample_surface_reflection(
    wi: Any, sample2: Any, alpha: Any, eta: Any = DEFAULT_ETA
) -> tuple[Any, Any, Any]:
    """Samples ``wo`` by GGX visible-normal sampling and mirror reflection about ``m``.

    Args:
        wi: ``mi.Vector3f`` unit direction, local frame, pointing away from the surface.
        sample2: ``mi.Point2f`` uniform samples in ``[0, 1)²``.
        alpha: GGX roughness, Python float > 0 (checked) or ``mi.Float`` (may be an AD
            variable; see Returns for what carries its gradient).
        eta: relative index sheet/air, Python float > 1 (checked) or ``mi.Float``.

    Returns:
        ``(wo, weight, pdf)``: ``mi.Vector3f`` sampled direction and ``mi.Float`` solid-angle
        pdf (equal to :func:`pdf_surface_reflection` at ``wo``), both detached: the sample
        is not reparameterised. ``mi.Float`` weight ``eval(wi, wo; alpha, eta) / pdf``
        (= ``F G1(wo, m)``, the throughput factor of a BSDF sample), attached through
        ``eval`` only, so its gradient is ``∂eval/∂(alpha, eta) / pdf``, the gradient of a
        detached-sample estimator. Weight and pdf are 0 where ``cos θ_i <= 0`` or ``wo``
        leaves below the horizon.

    Raises:
        ValueError: for a Python ``alpha`` not > 0 or ``eta`` not > 1 (or NaN).
    """
    import drjit as dr

    mi = _mi()
    api = "airr.optics.sample_surface_reflection()"
    alpha, eta = _check_alpha(api, alpha), _check_eta(api, eta)
    cos_i = wi.z
    # The sample is not reparameterised: wo and pdf are detached from alpha (explicitly,
    # whatever mi.MicrofacetDistribution would do with an AD alpha).
    distr = mi.MicrofacetDistribution(mi.MicrofacetType.GGX, dr.detach(alpha), True)
    m, pdf_m = distr.sample(dr.detach(wi), dr.detach(sample2))
    wo = dr.detach(mi.reflect(dr.detach(wi), m))
    wo_m = dr.dot(wo, m)
    active = (cos_i > 0.0) & (wo.z > 0.0) & (pdf_m > 0.0) & (wo_m > 0.0)
    pdf = dr.select(active, pdf_m / (4.0 * dr.select(active, wo_m, 1.0)), 0.0)
    value = eval_surface_reflection(wi, wo, alpha, eta)
    weight = dr.select(active, value / dr.select(active, pdf, 1.0), 0.0)
    return wo, weight, pdf


# ----------------------------------------------------------------------------------------
# NumPy reference (float64), written from the equations in the module docstring
# ----------------------------------------------------------------------------------------


def fresnel_dielectric_numpy(cos_theta_i: Any, eta: float = DEFAULT_ETA) -> tuple[np.ndarray, np.ndarray]:
    """Reference unpolarised Fresnel reflectance (Walter et al. 2007, Eq. 22), float64.

    Args:
        cos_theta_i: cosines, any shape; > 0 from outside, < 0 from inside (then ``1/eta``).
        eta: relative index inside/outside, > 1.

    Returns:
        ``(F, cos_theta_t)``: float64 arrays; ``cos_theta_t`` has the sign opposite to
        ``cos_theta_i`` (Mitsuba's convention) and is 0 under total internal reflection.

    Raises:
        ValueError: if ``eta`` is not finite and > 1.
    """
    eta = _check_eta("airr.optics.fresnel_dielectric_numpy()", eta)
    c_signed = np.asarray(cos_theta_i, dtype=np.float64)
    eta_rel = np.where(c_signed >= 0.0, eta, 1.0 / np.asarray(eta, dtype=np.float64))
    c = np.abs(c_signed)
    g2 = eta_rel**2 - 1.0 + c**2
    tir = g2 < 0.0
    g = np.sqrt(np.where(tir, 0.0, g2))
    with np.errstate(divide="ignore", invalid="ignore"):
        f = 0.5 * (g - c) ** 2 / (g + c) ** 2 * (
            1.0 + (c * (g + c) - 1.0) ** 2 / (c * (g - c) + 1.0) ** 2
        )
    f = np.where(tir | (g + c == 0.0), 1.0, f)
    cos_t = -np.sign(np.where(c_signed == 0.0, 1.0, c_signed)) * np.where(tir, 0.0, g / eta_rel)
    return f, cos_t


def _split(w: Any) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    w = np.asarray(w, dtype=np.float64)
    if w.shape[-1:] != (3,):
        raise ValueError(
            f"airr.optics.surface_reflection_numpy(): directions must have shape (..., 3), "
            f"got {w.shape!r}."
        )
    return w[..., 0], w[..., 1], w[..., 2]


def _ggx_terms_numpy(wi: Any, wo: Any, alpha: Any):
    ix, iy, iz = _split(wi)
    ox, oy, oz = _split(wo)
    alpha = np.asarray(alpha, dtype=np.float64)
    hx, hy, hz = ix + ox, iy + oy, iz + oz
    norm = np.sqrt(hx**2 + hy**2 + hz**2)
    norm = np.where(norm > 0.0, norm, 1.0)
    mx, my, mz = hx / norm, hy / norm, hz / norm
    active = (iz > 0.0) & (oz > 0.0)
    with np.errstate(divide="ignore", invalid="ignore"):
        cos2_m = mz**2
        tan2_m = (1.0 - cos2_m) / cos2_m
        d = alpha**2 / (np.pi * cos2_m**2 * (alpha**2 + tan2_m) ** 2)
        d = np.where(mz > 0.0, d, 0.0)

        def g1(vx, vy, vz):
            tan2_v = (vx**2 + vy**2) / vz**2
            g = 2.0 / (1.0 + np.sqrt(1.0 + alpha**2 * tan2_v))
            return np.where((vx * mx + vy * my + vz * mz) * vz > 0.0, g, 0.0)

        g1_i, g1_o = g1(ix, iy, iz), g1(ox, oy, oz)
    wi_m = ix * mx + iy * my + iz * mz
    wo_m = ox * mx + oy * my + oz * mz
    return active, d, g1_i, g1_o, wi_m, wo_m, iz


def surface_reflection_numpy(
    wi: Any, wo: Any, alpha: Any, eta: float = DEFAULT_ETA
) -> np.ndarray:
    """Reference ``f_R(wi, wo) · cos θ_o`` in float64 (same conventions as the Dr.Jit one).

    Args:
        wi, wo: unit directions, shape ``(..., 3)``, local frame, pointing away.
        alpha: GGX roughness > 0, scalar or broadcastable to ``(...)``.
        eta: relative index sheet/air, > 1.

    Returns:
        float64 array ``(...)`` in 1/sr, 0 outside the upper hemisphere.

    Raises:
        ValueError: for ``alpha`` not > 0, ``eta`` not > 1 (or NaN), or a last axis not 3.
    """
    api = "airr.optics.surface_reflection_numpy()"
    alpha, eta = _check_alpha(api, alpha), _check_eta(api, eta)
    active, d, g1_i, g1_o, wi_m, _, cos_i = _ggx_terms_numpy(wi, wo, alpha)
    f, _ = fresnel_dielectric_numpy(wi_m, eta)
    with np.errstate(divide="ignore", invalid="ignore"):
        value = f * d * g1_i * g1_o / (4.0 * cos_i)
    return np.where(active, value, 0.0)


def pdf_surface_reflection_numpy(wi: Any, wo: Any, alpha: Any) -> np.ndarray:
    """Reference solid-angle pdf of the visible-normal reflection sampling, float64.

    Args:
        wi, wo: unit directions, shape ``(..., 3)``, local frame, pointing away.
        alpha: GGX roughness > 0.

    Returns:
        float64 array ``(...)`` in 1/sr, 0 outside the upper hemisphere.

    Raises:
        ValueError: for ``alpha`` not > 0 (or NaN), or a last axis not 3.
    """
    alpha = _check_alpha("airr.optics.pdf_surface_reflection_numpy()", alpha)
    active, d, g1_i, _, wi_m, wo_m, cos_i = _ggx_terms_numpy(wi, wo, alpha)
    active &= wi_m > 0.0
    with np.errstate(divide="ignore", invalid="ignore"):
        pdf = g1_i * wi_m * d / cos_i / (4.0 * wo_m)
    return np.where(active, pdf, 0.0)
