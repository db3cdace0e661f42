"""Tests of the GGX rough-dielectric surface term (airr/optics/surface.py, docs/design-notes.md, section 2)."""
from __future__ import annotations

import math

import numpy as np
import pytest

from airr.optics.surface import (
    DEFAULT_ETA,
    eval_surface_reflection,
    fresnel_dielectric,
    fresnel_dielectric_numpy,
    pdf_surface_reflection,
    pdf_surface_reflection_numpy,
    sample_surface_reflection,
    surface_reflection_numpy,
)

ALPHAS = (0.05, 0.1, 0.3, 0.6)
ETA = DEFAULT_ETA
# Relative tolerance with an absolute floor: |x - ref| <= REL * |ref| + ABS.
REL, ABS = 1e-4, 1e-6


def _sph(theta_deg, phi_deg) -> np.ndarray:
    th, ph = np.deg2rad(theta_deg), np.deg2rad(phi_deg)
    return np.stack([np.sin(th) * np.cos(ph), np.sin(th) * np.sin(ph), np.cos(th)], axis=-1)


def _grid() -> tuple[np.ndarray, np.ndarray]:
    """wi, wo (N, 3): 7 x 2 incident and 7 x 8 outgoing directions, all pairs.

    Includes normal incidence, grazing (85°), the exact mirror direction (phi_o = phi_i +
    180°, theta_o = theta_i) and backscatter; rounded to float32 so that float64
    references see the same directions as the float32 renderer.
    """
    ti, pi_ = [0, 15, 30, 45, 60, 75, 85.0], [0.0, 30.0]
    to, po = [0, 15, 30, 45, 60, 70, 85.0], [0, 45, 90, 135, 170, 180, 210, 300.0]
    g = np.stack(np.meshgrid(ti, pi_, to, po, indexing="ij"), -1).reshape(-1, 4)
    wi, wo = _sph(g[:, 0], g[:, 1]), _sph(g[:, 2], g[:, 3])
    return wi.astype(np.float32).astype(np.float64), wo.astype(np.float32).astype(np.float64)


def _vec(mi, w: np.ndarray):
    return mi.Vector3f(*(mi.Float(w[:, k].astype(np.float32)) for k in range(3)))


def _mitsuba_roughdielectric(mi, alpha: float, eta: float = ETA):
    return mi.load_dict(
        {
            "type": "roughdielectric",
            "distribution": "ggx",
            "alpha": alpha,
            "int_ior": eta,
            "ext_ior": 1.0,
            "sample_visible": True,
        }
    )


def _reflection_ctx(mi):
    # Only component 0 (glossy reflection) of roughdielectric.
    return mi.BSDFContext(mi.TransportMode.Radiance, mi.BSDFFlags.GlossyReflection, 0)


def _si(mi, dr, wi: np.ndarray):
    si = dr.zeros(mi.SurfaceInteraction3f, len(wi))
    si.wi = _vec(mi, wi)
    return si


def _assert_close(got, ref, rel=REL, abs_=ABS):
    got, ref = np.asarray(got, np.float64), np.asarray(ref, np.float64)
    excess = np.abs(got - ref) - (rel * np.abs(ref) + abs_)
    worst = int(np.argmax(excess))
    assert excess[worst] <= 0.0, (worst, got[worst], ref[worst])


# -- agreement with Mitsuba's roughdielectric ---------------------------------------------


@pytest.mark.parametrize("alpha", ALPHAS)
def test_eval_matches_mitsuba_roughdielectric(mi_variant, alpha):
    import drjit as dr
    import mitsuba as mi

    wi, wo = _grid()
    bsdf = _mitsuba_roughdielectric(mi, alpha)
    ref = bsdf.eval(_reflection_ctx(mi), _si(mi, dr, wi), _vec(mi, wo))[0].numpy()
    got = eval_surface_reflection(_vec(mi, wi), _vec(mi, wo), alpha, ETA).numpy()
    assert np.count_nonzero(ref) > 0.8 * len(ref)  # the grid exercises the lobe
    _assert_close(got, ref)
    _assert_close(surface_reflection_numpy(wi, wo, alpha, ETA), ref)
    _assert_close(got, surface_reflection_numpy(wi, wo, alpha, ETA))


@pytest.mark.parametrize("alpha", ALPHAS)
def test_pdf_matches_mitsuba_reflection_only(mi_variant, alpha):
    import drjit as dr
    import mitsuba as mi

    wi, wo = _grid()
    bsdf = _mitsuba_roughdielectric(mi, alpha)
    si = _si(mi, dr, wi)
    ref = bsdf.pdf(_reflection_ctx(mi), si, _vec(mi, wo)).numpy()
    got = pdf_surface_reflection(_vec(mi, wi), _vec(mi, wo), alpha, ETA).numpy()
    _assert_close(got, ref)
    _assert_close(pdf_surface_reflection_numpy(wi, wo, alpha), ref)
    # With both lobes enabled Mitsuba picks reflection with probability F(wi·m): its pdf is
    # F times ours. (The BSDF that calls us has no transmission lobe, so ours is right.)
    both = bsdf.pdf(mi.BSDFContext(), si, _vec(mi, wo)).numpy()
    m = wi + wo
    m /= np.linalg.norm(m, axis=-1, keepdims=True)
    f, _ = fresnel_dielectric_numpy(np.sum(wi * m, axis=-1), ETA)
    _assert_close(both, f * ref)


def test_outside_upper_hemisphere_is_zero(mi_variant):
    import mitsuba as mi

    wi = np.array([[0.0, 0.0, 1.0], [0.6, 0.0, -0.8], [0.6, 0.0, 0.8], [1.0, 0.0, 0.0]])
    wo = np.array([[0.6, 0.0, -0.8], [0.0, 0.0, 1.0], [-0.6, 0.0, 0.8], [-1.0, 0.0, 0.0]])
    got = eval_surface_reflection(_vec(mi, wi), _vec(mi, wo), 0.3, ETA).numpy()
    pdf = pdf_surface_reflection(_vec(mi, wi), _vec(mi, wo), 0.3, ETA).numpy()
    np.testing.assert_array_equal(got[[0, 1, 3]], 0.0)
    np.testing.assert_array_equal(pdf[[0, 1, 3]], 0.0)
    assert got[2] > 0.0 and pdf[2] > 0.0
    np.testing.assert_array_equal(surface_reflection_numpy(wi, wo, 0.3)[[0, 1, 3]], 0.0)


def test_known_answer_at_normal_incidence():
    # wi = wo = n: m = n, D = 1/(π α²), G1 = 1, F = ((η-1)/(η+1))²: f cos = F / (4 π α²).
    n = np.array([0.0, 0.0, 1.0])
    for alpha in ALPHAS:
        want = ((ETA - 1) / (ETA + 1)) ** 2 / (4 * math.pi * alpha**2)
        assert surface_reflection_numpy(n, n, alpha, ETA) == pytest.approx(want, rel=1e-14)
        assert pdf_surface_reflection_numpy(n, n, alpha) == pytest.approx(
            1 / (4 * math.pi * alpha**2), rel=1e-14
        )


# -- Fresnel ------------------------------------------------------------------------------


def test_fresnel_matches_reference_and_known_values(mi_variant):
    import mitsuba as mi

    cos = np.concatenate([np.linspace(-1.0, 1.0, 401), [1e-4, -1e-4]])
    for eta in (1.2, ETA, 2.0):
        f, ct = fresnel_dielectric(mi.Float(cos.astype(np.float32)), eta)
        f_ref, ct_ref = fresnel_dielectric_numpy(cos.astype(np.float32), eta)
        np.testing.assert_allclose(f.numpy(), f_ref, rtol=1e-5, atol=1e-6)
        np.testing.assert_allclose(ct.numpy(), ct_ref, rtol=1e-5, atol=1e-5)
        # Normal incidence, both sides: ((η-1)/(η+1))²; grazing: 1.
        f0 = ((eta - 1) / (eta + 1)) ** 2
        np.testing.assert_allclose(fresnel_dielectric_numpy([1.0, -1.0], eta)[0], f0, rtol=1e-14)
        assert fresnel_dielectric_numpy(0.0, eta)[0] == pytest.approx(1.0)
    # Total internal reflection from inside beyond the critical angle.
    crit = math.sqrt(1 - 1 / ETA**2)  # cos of the critical angle, inside
    f, ct = fresnel_dielectric_numpy(-(crit - 1e-3), ETA)
    assert f == 1.0 and ct == 0.0
    # Snell: sin θt = sin θi / η, outgoing on the other side.
    f, ct = fresnel_dielectric_numpy(math.cos(math.radians(40)), ETA)
    assert -ct == pytest.approx(math.sqrt(1 - (math.sin(math.radians(40)) / ETA) ** 2))


def test_fresnel_reference_matches_s_and_p_form():
    # Walter's closed form against the textbook r_s, r_p average.
    c = np.linspace(0.01, 1.0, 50)
    ct = np.sqrt(1 - (1 - c**2) / ETA**2)
    rs = (c - ETA * ct) / (c + ETA * ct)
    rp = (ETA * c - ct) / (ETA * c + ct)
    np.testing.assert_allclose(fresnel_dielectric_numpy(c, ETA)[0], 0.5 * (rs**2 + rp**2), rtol=1e-13)


# -- sampling -----------------------------------------------------------------------------


def _uniform2(mi, n: int, seed: int):
    rng = np.random.default_rng(seed)
    s = rng.random((2, n)).astype(np.float32)
    return mi.Point2f(mi.Float(s[0]), mi.Float(s[1]))


@pytest.mark.parametrize("alpha", ALPHAS)
def test_sample_weight_is_eval_over_pdf_and_matches_mitsuba(mi_variant, alpha):
    import drjit as dr
    import mitsuba as mi

    n = 4096
    for theta_i in (0.0, 40.0, 80.0):
        wi_np = np.repeat(_sph(theta_i, 20.0)[None].astype(np.float32).astype(np.float64), n, 0)
        wi = _vec(mi, wi_np)
        s2 = _uniform2(mi, n, seed=int(theta_i))
        wo, weight, pdf = sample_surface_reflection(wi, s2, alpha, ETA)
        wo_np = np.stack([wo.x.numpy(), wo.y.numpy(), wo.z.numpy()], -1).astype(np.float64)
        valid = pdf.numpy() > 0
        assert valid.mean() > 0.5
        assert np.all(wo_np[valid, 2] > 0) and np.all(weight.numpy()[~valid] == 0)
        # weight == eval / pdf and pdf == pdf_surface_reflection at the sampled wo.
        ev = eval_surface_reflection(wi, wo, alpha, ETA).numpy()
        pdf_at = pdf_surface_reflection(wi, wo, alpha, ETA).numpy()
        _assert_close(pdf.numpy()[valid], pdf_at[valid], rel=1e-4, abs_=1e-6)
        np.testing.assert_allclose(
            weight.numpy()[valid], ev[valid] / pdf.numpy()[valid], rtol=1e-5, atol=1e-7
        )
        assert np.all(weight.numpy() <= 1.0 + 1e-6)  # weight = F G1 <= 1
        # Mitsuba's roughdielectric, reflection-only context, same sample: same wo, weight.
        bsdf = _mitsuba_roughdielectric(mi, alpha)
        bs, w_ref = bsdf.sample(_reflection_ctx(mi), _si(mi, dr, wi_np), mi.Float(0.5), s2)
        ref_wo = np.stack([bs.wo.x.numpy(), bs.wo.y.numpy(), bs.wo.z.numpy()], -1)
        np.testing.assert_allclose(wo_np, ref_wo, atol=2e-6)
        _assert_close(weight.numpy()[valid], w_ref[0].numpy()[valid])
        _assert_close(pdf.numpy()[valid], bs.pdf.numpy()[valid])


def _chi2_test(alpha_sample: float, alpha_pdf: float, theta_i: float):
    import drjit as dr
    import mitsuba as mi
    from mitsuba import chi2

    wi_np = _sph(theta_i, 0.0)

    def wi_of(n: int):
        return mi.Vector3f(*(dr.full(mi.Float, float(c), n) for c in wi_np))

    def sample_func(s):
        wo, weight, _ = sample_surface_reflection(
            wi_of(dr.width(s)), mi.Point2f(s.x, s.y), alpha_sample, ETA
        )
        # As mitsuba.chi2.BSDFAdapter: count every sample with a non-zero weight.
        return wo, dr.select(weight > 0.0, 1.0, 0.0)

    def pdf_func(wo):
        return pdf_surface_reflection(wi_of(dr.width(wo)), wo, alpha_pdf, ETA)

    return chi2.ChiSquareTest(
        domain=chi2.SphericalDomain(),
        sample_func=sample_func,
        pdf_func=pdf_func,
        sample_dim=2,
        sample_count=1_000_000,
        res=101,
        ires=8,
        seed=11,
    )


@pytest.mark.parametrize("alpha, theta_i", [(0.1, 30.0), (0.3, 70.0), (0.6, 0.0), (0.6, 80.0)])
def test_sampling_matches_pdf_chi2(mi_variant, alpha, theta_i):
    test = _chi2_test(alpha, alpha, theta_i)
    assert test.run(0.01, quiet=True), test.messages


def test_chi2_rejects_a_wrong_pdf(mi_variant, tmp_path, monkeypatch):
    # Negative control: sampling at alpha = 0.3 against the pdf at 0.31 must be rejected
    # (the test writes chi2_data.py to the working directory when it rejects).
    monkeypatch.chdir(tmp_path)
    assert not _chi2_test(0.3, 0.31, 70.0).run(0.01, quiet=True)


@pytest.mark.parametrize("theta_i", [0.0, 30.0, 60.0, 80.0])
def test_energy_below_one_and_close_to_fresnel_when_smooth(mi_variant, theta_i):
    import mitsuba as mi

    n = 1 << 18
    wi_np = np.repeat(_sph(theta_i, 0.0)[None], n, 0)
    wi = _vec(mi, wi_np)
    f_spec, _ = fresnel_dielectric_numpy(math.cos(math.radians(theta_i)), ETA)
    albedos = []
    for alpha in ALPHAS:
        _, weight, _ = sample_surface_reflection(wi, _uniform2(mi, n, 5), alpha, ETA)
        w = weight.numpy().astype(np.float64)
        albedo, err = w.mean(), w.std() / math.sqrt(n)
        albedos.append(albedo)
        assert 0.0 < albedo <= 1.0
        # Single-scattering microfacet reflection loses energy to shadowing-masking, so it
        # stays below the smooth Fresnel reflectance; 2 % allows for F(wi·m) > F(cos θi)
        # on tilted facets at small roughness (measured: +0.5 % at 30°, alpha = 0.05).
        assert albedo <= 1.02 * f_spec + 5 * err
        if alpha == 0.05 and theta_i <= 60:
            # A nearly smooth surface reflects the Fresnel fraction (G loses < 1 %).
            assert albedo == pytest.approx(f_spec, rel=0.02)
    # Rougher: more shadowing-masking, less energy (flat within the noise at small alpha).
    assert np.all(np.diff(albedos) <= 1e-4) and albedos[-1] < 0.9 * albedos[0], albedos


def test_albedo_by_quadrature_matches_sampling(mi_variant):
    # Independent of the sampler: integrate the float64 reference over the hemisphere on a
    # (cos θ, φ) midpoint grid and compare with the mean sample weight.
    import mitsuba as mi

    alpha, theta_i = 0.3, 50.0
    wi1 = _sph(theta_i, 0.0)
    nc, nphi = 800, 800
    c = (np.arange(nc) + 0.5) / nc
    phi = (np.arange(nphi) + 0.5) / nphi * 2 * np.pi
    cc, pp = np.meshgrid(c, phi, indexing="ij")
    s = np.sqrt(1 - cc**2)
    wo = np.stack([s * np.cos(pp), s * np.sin(pp), cc], -1).reshape(-1, 3)
    f = surface_reflection_numpy(np.broadcast_to(wi1, wo.shape), wo, alpha, ETA)
    quad = f.sum() * (1.0 / nc) * (2 * np.pi / nphi)
    # ... and the pdf integrates to the fraction of samples that stay above the horizon.
    pdf_mass = pdf_surface_reflection_numpy(np.broadcast_to(wi1, wo.shape), wo, alpha).sum() * (
        1.0 / nc
    ) * (2 * np.pi / nphi)
    n = 1 << 18
    wi = _vec(mi, np.repeat(wi1[None], n, 0))
    _, weight, pdf = sample_surface_reflection(wi, _uniform2(mi, n, 9), alpha, ETA)
    w = weight.numpy().astype(np.float64)
    assert w.mean() == pytest.approx(quad, abs=4 * w.std() / math.sqrt(n) + 1e-4)
    assert (pdf.numpy() > 0).mean() == pytest.approx(pdf_mass, abs=5e-3)
    assert pdf_mass <= 1.0 + 1e-3


# -- gradients ----------------------------------------------------------------------------


def test_gradients_in_alpha_and_eta_match_finite_differences(mi_variant):
    import drjit as dr
    import mitsuba as mi

    wi, wo = _grid()
    keep = (wi[:, 2] > 0.1) & (wo[:, 2] > 0.1)
    wi, wo = wi[keep], wo[keep]
    for alpha0 in (0.1, 0.3):
        alpha = mi.Float(alpha0)
        eta = mi.Float(ETA)
        dr.enable_grad(alpha, eta)
        value = eval_surface_reflection(_vec(mi, wi), _vec(mi, wo), alpha, eta)
        loss = dr.sum(value)
        dr.backward(loss)
        h = 1e-6
        fd_a = (
            surface_reflection_numpy(wi, wo, alpha0 + h, ETA).sum()
            - surface_reflection_numpy(wi, wo, alpha0 - h, ETA).sum()
        ) / (2 * h)
        fd_e = (
            surface_reflection_numpy(wi, wo, alpha0, ETA + h).sum()
            - surface_reflection_numpy(wi, wo, alpha0, ETA - h).sum()
        ) / (2 * h)
        # float32 sums of ~700 terms: 1e-3 relative.
        assert dr.grad(alpha)[0] == pytest.approx(fd_a, rel=1e-3)
        assert dr.grad(eta)[0] == pytest.approx(fd_e, rel=1e-3)
        assert np.isfinite(dr.grad(alpha)[0]) and np.isfinite(dr.grad(eta)[0])


def test_sample_is_detached_and_weight_gradient_is_eval_gradient_over_pdf(mi_variant):
    import drjit as dr
    import mitsuba as mi

    alpha0, n = 0.3, 256
    wi_np = np.repeat(_sph(50.0, 10.0)[None], n, 0)
    alpha = mi.Float(alpha0)
    dr.enable_grad(alpha)
    wo, weight, pdf = sample_surface_reflection(_vec(mi, wi_np), _uniform2(mi, n, 2), alpha, ETA)
    assert not dr.grad_enabled(wo) and not dr.grad_enabled(pdf) and dr.grad_enabled(weight)
    dr.forward(alpha)
    wo_np = np.stack([wo.x.numpy(), wo.y.numpy(), wo.z.numpy()], -1).astype(np.float64)
    wi32 = wi_np.astype(np.float32).astype(np.float64)
    h = 1e-6
    d_eval = (
        surface_reflection_numpy(wi32, wo_np, alpha0 + h, ETA)
        - surface_reflection_numpy(wi32, wo_np, alpha0 - h, ETA)
    ) / (2 * h)
    p = pdf.numpy().astype(np.float64)
    valid = p > 0
    np.testing.assert_allclose(
        dr.grad(weight).numpy()[valid], d_eval[valid] / p[valid], rtol=2e-3, atol=1e-5
    )


def test_gradient_is_finite_with_inactive_lanes(mi_variant):
    # Directions below the horizon must contribute 0, not NaN, to the gradient.
    import drjit as dr
    import mitsuba as mi

    wi = np.array([[0.0, 0.0, 1.0], [1.0, 0.0, 0.0], [0.6, 0.0, -0.8], [0.6, 0.0, 0.8]])
    wo = np.array([[1.0, 0.0, 0.0], [-1.0, 0.0, 0.0], [0.0, 0.0, 1.0], [-0.6, 0.0, 0.8]])
    alpha = mi.Float(0.2)
    dr.enable_grad(alpha)
    loss = dr.sum(eval_surface_reflection(_vec(mi, wi), _vec(mi, wo), alpha, ETA))
    loss += dr.sum(pdf_surface_reflection(_vec(mi, wi), _vec(mi, wo), alpha, ETA))
    dr.backward(loss)
    assert np.isfinite(dr.grad(alpha)[0]) and dr.grad(alpha)[0] != 0.0


# -- bad input ---------------------------------------------------------------------------


@pytest.mark.parametrize("alpha", [0.0, -0.1, float("nan")])
def test_bad_alpha(mi_variant, alpha):
    import mitsuba as mi

    v = mi.Vector3f(0, 0, 1)
    msg = r"\(\): 'alpha' \(GGX roughness\) must be finite and > 0, got "
    with pytest.raises(ValueError, match=r"eval_surface_reflection" + msg):
        eval_surface_reflection(v, v, alpha, ETA)
    with pytest.raises(ValueError, match=r"pdf_surface_reflection" + msg):
        pdf_surface_reflection(v, v, alpha, ETA)
    with pytest.raises(ValueError, match=r"sample_surface_reflection" + msg):
        sample_surface_reflection(v, mi.Point2f(0.5, 0.5), alpha, ETA)
    with pytest.raises(ValueError, match=r"surface_reflection_numpy" + msg):
        surface_reflection_numpy([0, 0, 1], [0, 0, 1], alpha, ETA)


@pytest.mark.parametrize("eta", [1.0, 0.7, float("nan"), float("inf")])
def test_bad_eta(mi_variant, eta):
    import mitsuba as mi

    v = mi.Vector3f(0, 0, 1)
    msg = r"\(\): 'eta' \(relative index, sheet/air\) must be finite and > 1, got "
    with pytest.raises(ValueError, match=r"eval_surface_reflection" + msg):
        eval_surface_reflection(v, v, 0.3, eta)
    with pytest.raises(ValueError, match=r"sample_surface_reflection" + msg):
        sample_surface_reflection(v, mi.Point2f(0.5, 0.5), 0.3, eta)
    with pytest.raises(ValueError, match=r"fresnel_dielectric" + msg):
        fresnel_dielectric(mi.Float(0.5), eta)
    with pytest.raises(ValueError, match=r"surface_reflection_numpy" + msg):
        surface_reflection_numpy([0, 0, 1], [0, 0, 1], 0.3, eta)


def test_bad_direction_shape():
    with pytest.raises(ValueError, match=r"must have shape \(\.\.\., 3\), got \(2,\)"):
        surface_reflection_numpy([0.0, 1.0], [0.0, 0.0, 1.0], 0.3)
