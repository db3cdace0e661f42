"""The airr_retroreflector BSDF: sampling against its pdf (mitsuba.chi2), the surface term
against Mitsuba's roughdielectric, and the retro weight."""
from __future__ import annotations

import math

import drjit as dr
import mitsuba as mi
import numpy as np
import pytest

import airr  # noqa: F401  (sets the variant)
import airr.render.bsdf  # noqa: F401  (registers the plugin)

RETRO_ONLY = 1


def _wi(theta_deg: float, phi_deg: float = 0.0):
    t, p = math.radians(theta_deg), math.radians(phi_deg)
    return mi.ScalarVector3f(math.sin(t) * math.cos(p), math.sin(t) * math.sin(p), math.cos(t))


def _chi2(plugin: dict, wi, component=None) -> tuple[bool, str]:
    from mitsuba.chi2 import BSDFAdapter, ChiSquareTest, SphericalDomain

    if component is None:
        ctx = mi.BSDFContext()
    else:
        ctx = mi.BSDFContext(mi.TransportMode.Radiance, +mi.BSDFFlags.All, component)
    sample_func, pdf_func = BSDFAdapter(plugin["type"], plugin, wi=wi, ctx=ctx)
    test = ChiSquareTest(
        domain=SphericalDomain(), sample_func=sample_func, pdf_func=pdf_func, sample_dim=3, res=201, ires=16
    )
    return test.run(), test.messages


# Lobe widths the 201-bin spherical grid can resolve: the first zero of the lobe at pi / a is
# 45 to 11 degrees wide for a = 4 to 16. (At the physical a ~ 600 the lobe is 0.3 degrees;
# the sampling code is the same, only the scale differs.) Near-normal incidence is tested at
# 3 degrees: a lobe centred exactly on the grid's pole (theta = 0) is where the (cos theta,
# phi) grid integrates the pdf least accurately (there it gives p = 0.006 at 1e6 samples
# and p = 0.14 at 4e6).
@pytest.mark.parametrize(
    "a, k_lobes, theta_deg, lattice_deg",
    [(4.0, 3.0, 3.0, 0.0), (8.0, 4.0, 30.0, 12.0), (16.0, 5.0, 60.0, 0.0), (30.0, 10.0, 20.0, 45.0)],
)
def test_retro_lobe_sampling_matches_its_pdf(a, k_lobes, theta_deg, lattice_deg):
    plugin = {
        "type": "airr_retroreflector",
        "a": a,
        "k_lobes": k_lobes,
        "lattice_azimuth_deg": lattice_deg,
    }
    ok, messages = _chi2(plugin, _wi(theta_deg, 17.0), component=RETRO_ONLY)
    assert ok, messages


@pytest.mark.parametrize("theta_deg, alpha", [(10.0, 0.2), (50.0, 0.4)])
def test_full_mixture_sampling_matches_its_pdf(theta_deg, alpha):
    plugin = {"type": "airr_retroreflector", "a": 6.0, "k_lobes": 3.0, "alpha": alpha, "mu": 0.5}
    ok, messages = _chi2(plugin, _wi(theta_deg))
    assert ok, messages


def _eval_grid(bsdf, wi_list, wo_list):
    wi = mi.Vector3f(*np.array(wi_list).T.astype(np.float32))
    wo = mi.Vector3f(*np.array(wo_list).T.astype(np.float32))
    si = dr.zeros(mi.SurfaceInteraction3f, len(wi_list))
    si.wi = wi
    return np.array(bsdf.eval(mi.BSDFContext(), si, wo))[0] if np.array(bsdf.eval(mi.BSDFContext(), si, wo)).ndim > 1 else np.array(bsdf.eval(mi.BSDFContext(), si, wo))


@pytest.mark.parametrize("alpha", [0.05, 0.1, 0.3, 0.6])
def test_with_mu_zero_reflection_equals_roughdielectric(alpha):
    eta = 1.49
    ours = mi.load_dict({"type": "airr_retroreflector", "a": 600.0, "mu": 0.0, "alpha": alpha, "eta": eta})
    ref = mi.load_dict(
        {"type": "roughdielectric", "distribution": "ggx", "alpha": alpha, "int_ior": eta, "ext_ior": 1.0}
    )
    wi_list, wo_list = [], []
    for ti in (5.0, 30.0, 60.0, 80.0):
        directions = [(to, po) for to in (0.0, 20.0, 45.0, 70.0) for po in (0.0, 90.0, 180.0, 250.0)]
        directions.append((ti, 210.0))  # the mirror direction: the specular peak
        for to, po in directions:
            wi_list.append(np.array(_wi(ti, 30.0)))
            wo_list.append(np.array(_wi(to, po)))
    got = _eval_grid(ours, wi_list, wo_list)
    want = _eval_grid(ref, wi_list, wo_list)
    err = np.abs(got - want) / np.maximum(np.abs(want), 1e-6)
    assert err.max() < 1e-4, (err.max(), got[err.argmax()], want[err.argmax()])
    assert want.min() > 0.0  # every pair is in the reflection lobe's support: no trivial zeros


def test_retro_weight_is_its_albedo():
    """Sampled retro weight = mu A(theta_t) (1 - F_i)(1 - F_o) (the lobe is sampled exactly)."""
    mu, eta = 0.7, 1.49
    bsdf = mi.load_dict({"type": "airr_retroreflector", "a": 600.0, "mu": mu, "eta": eta})
    n = 1000
    si = dr.zeros(mi.SurfaceInteraction3f, n)
    si.wi = _wi(0.0)
    rng = np.random.default_rng(0)
    ctx = mi.BSDFContext(mi.TransportMode.Radiance, +mi.BSDFFlags.All, RETRO_ONLY)
    bs, weight = bsdf.sample(
        ctx, si, mi.Float(rng.random(n)), mi.Point2f(mi.Float(rng.random(n)), mi.Float(rng.random(n)))
    )
    F0 = ((eta - 1) / (eta + 1)) ** 2
    w = np.array(weight)[0] if np.array(weight).ndim > 1 else np.array(weight)
    np.testing.assert_allclose(w, mu * (2.0 / 3.0) * (1 - F0) ** 2, rtol=5e-3)
    wo = np.array(bs.wo)
    dev = np.degrees(np.arccos(np.clip(wo[2], -1, 1)))
    assert dev.max() < math.degrees(10 * math.pi / 600.0) * math.sqrt(2) + 1e-3
    assert np.median(dev) < math.degrees(math.pi / 600.0)


def test_traverse_exposes_the_parameters():
    scene = mi.load_dict({"type": "scene", "s": {"type": "rectangle", "bsdf": {"type": "airr_retroreflector"}}})
    params = mi.traverse(scene)
    for key in ("a", "mu", "c_mm"):
        assert f"s.bsdf.{key}" in params
        assert params.flags(f"s.bsdf.{key}") & mi.ParamFlags.NonDifferentiable.value == 0
    for key in ("alpha", "eta", "lattice_azimuth_deg", "k_lobes"):
        assert f"s.bsdf.{key}" in params
