"""Tests of the sinc² diffraction lobe (airr/optics/diffraction.py, docs/design-notes.md, section 2)."""
from __future__ import annotations

import math

import numpy as np
import pytest
from scipy import integrate, stats

from airr.optics import diffraction as dif
from airr.optics.diffraction import (
    DEFAULT_K_LOBES,
    Sinc2Sampler,
    deviation_pdf,
    get_sampler,
    sample_deviation,
    sinc2_cdf,
    sinc2_pdf,
    subaperture_orientations_rad,
)

K_PI = DEFAULT_K_LOBES * math.pi


@pytest.fixture(scope="module")
def sampler() -> Sinc2Sampler:
    return get_sampler()


# -- density and CDF (known answers) ------------------------------------------------------


def test_cdf_ends_and_symmetry():
    assert sinc2_cdf(-K_PI) == 0.0
    assert sinc2_cdf(K_PI) == 1.0
    assert sinc2_cdf(-2 * K_PI) == 0.0 and sinc2_cdf(3 * K_PI) == 1.0
    assert sinc2_cdf(0.0) == pytest.approx(0.5, abs=1e-15)
    t = np.linspace(0.0, K_PI, 101)
    np.testing.assert_allclose(sinc2_cdf(t) + sinc2_cdf(-t), 1.0, atol=1e-14)


@pytest.mark.parametrize("k_lobes", [DEFAULT_K_LOBES, 3.0, 2.5])
def test_pdf_integrates_to_one_and_matches_cdf(k_lobes):
    t_max = k_lobes * math.pi
    # Quadrature with the zeros of sinc² as break points: 1e-10 is quad's own accuracy.
    zeros = [n * math.pi for n in range(-int(k_lobes), int(k_lobes) + 1)]
    total, _ = integrate.quad(sinc2_pdf, -t_max, t_max, args=(k_lobes,), points=zeros, limit=400)
    assert total == pytest.approx(1.0, abs=1e-10)
    for t in (-t_max + 0.3, -1.0, 0.2, 2.0, t_max - 0.01):
        part, _ = integrate.quad(sinc2_pdf, -t_max, t, args=(k_lobes,), limit=400)
        assert sinc2_cdf(t, k_lobes) == pytest.approx(part, abs=1e-10)
    assert sinc2_pdf(t_max * 1.0001, k_lobes) == 0.0


def test_truncated_mass_is_about_one_over_k_pi_squared():
    # Documented reason for DEFAULT_K_LOBES: the mass of the untruncated sinc² beyond K π
    # is ~1/(K π²), about 1 % at K = 10. Z → π as K → ∞.
    z = dif._normaliser(DEFAULT_K_LOBES)
    lost = 1.0 - z / math.pi
    assert lost == pytest.approx(1.0 / (DEFAULT_K_LOBES * math.pi**2), rel=1e-3)
    assert 0.009 < lost < 0.011


def test_pdf_known_values():
    z = dif._normaliser(DEFAULT_K_LOBES)
    assert sinc2_pdf(0.0) == pytest.approx(1.0 / z, rel=1e-15)
    assert sinc2_pdf(math.pi) == pytest.approx(0.0, abs=1e-30)
    assert sinc2_pdf(math.pi / 2) == pytest.approx((2 / math.pi) ** 2 / z, rel=1e-14)


def test_deviation_pdf_is_the_scaled_product():
    a = 600.0
    u, v = np.array([0.0, 1e-3, -2e-3]), np.array([5e-4, 0.0, 3e-3])
    expected = a**2 * sinc2_pdf(a * u) * sinc2_pdf(a * v)
    np.testing.assert_allclose(deviation_pdf(u, v, a), expected, rtol=1e-15)


# -- the sampler against its pdf ----------------------------------------------------------


def _chi2_pvalue(t: np.ndarray) -> float:
    edges = np.linspace(-K_PI, K_PI, 202)
    observed, _ = np.histogram(t, edges)
    expected = np.diff(sinc2_cdf(edges)) * t.size
    keep = expected >= 5
    chi2 = np.sum((observed[keep] - expected[keep]) ** 2 / expected[keep])
    return float(stats.chi2.sf(chi2, keep.sum() - 1))


def test_numpy_sampler_matches_pdf_chi2_and_ks(sampler):
    # 1e6 samples with a fixed seed. Bins: 201 equal-width bins over [-K π, K π] (width
    # ~0.31, narrow enough to resolve every side lobe and its zeros), expected counts from
    # the closed-form CDF; bins expecting < 5 are dropped (chi-square validity). The
    # statistic is compared at significance 1e-3: with a fixed seed the test is
    # deterministic, and a sampler with a systematic error (such as the flat cells of a
    # uniform-probability icdf table near the zeros, see DEFAULT_N_TABLE) fails by orders
    # of magnitude at this bin width (negative control below). KS uses the exact CDF.
    rng = np.random.default_rng(20261212)
    t = sampler.sample(rng.random(1_000_000))
    assert np.all(np.abs(t) <= K_PI)
    assert _chi2_pvalue(t) > 1e-3
    assert stats.kstest(t, sinc2_cdf).pvalue > 1e-3


def test_chi2_rejects_a_uniform_probability_icdf_table(sampler):
    # Negative control for the test above: linear interpolation of t at 4097 uniform
    # probability levels (exact nodes!) has flat cells ~1 wide around the zeros of sinc²;
    # the same statistic with the same seed must reject it.
    levels = sampler.sample(np.linspace(0.0, 1.0, 4097))
    x = np.random.default_rng(20261212).random(1_000_000) * 4096
    i = np.minimum(x.astype(np.int64), 4095)
    t = levels[i] + (x - i) * (levels[i + 1] - levels[i])
    assert _chi2_pvalue(t) < 1e-6


def test_sampled_cdf_is_exact_at_the_nodes(sampler):
    # Inverting the table at its own CDF values must return its nodes: the only error left
    # is the flat density inside a cell of width K π / (n_table - 1).
    t = sampler.sample(sampler.cdf_nodes)
    np.testing.assert_allclose(t, sampler.t_nodes, atol=1e-12)
    grid = np.linspace(0.0, 1.0, 2001)
    np.testing.assert_allclose(sinc2_cdf(sampler.sample(grid)), grid, atol=2e-6)


def test_drjit_sampler_matches_pdf_with_mitsuba_chi2(mi_variant, sampler):
    import mitsuba as mi
    from mitsuba import chi2

    test = chi2.ChiSquareTest(
        domain=chi2.LineDomain([-sampler.t_max, sampler.t_max]),
        sample_func=lambda s: mi.Vector2f(sampler.sample_drjit(s.x), 0.0),
        pdf_func=sampler.pdf_drjit,
        sample_dim=1,
        sample_count=1_000_000,
        res=201,
        ires=8,
        seed=7,
    )
    assert test.run(0.01, quiet=True), test.messages


def test_numpy_and_drjit_samplers_agree(mi_variant, sampler):
    import mitsuba as mi

    rng = np.random.default_rng(1)
    u = np.concatenate([rng.random(200_000), [0.0, 0.5, 1.0 - 2**-24]]).astype(np.float32)
    t_np = sampler.sample(u.astype(np.float64))
    t_dr = sampler.sample_drjit(mi.Float(u)).numpy()
    # Compared in probability: the float32 table and arithmetic move a sample by at most
    # a few float32 ulps of the CDF (~3e-8), wherever the inverse CDF is steep.
    np.testing.assert_allclose(sinc2_cdf(t_dr), sinc2_cdf(t_np), atol=2e-7)
    np.testing.assert_allclose(t_dr, t_np, atol=1e-3)
    assert t_dr[-3] == -sampler.t_max and t_dr[-2] == 0.0


def test_drjit_pdf_matches_numpy(mi_variant, sampler):
    import mitsuba as mi

    t = np.concatenate([np.linspace(-1.1 * K_PI, 1.1 * K_PI, 10001), [0.0, 1e-6, -3e-5]])
    got = sampler.pdf_drjit(mi.Float(t.astype(np.float32))).numpy()
    want = sinc2_pdf(t.astype(np.float32).astype(np.float64))
    np.testing.assert_allclose(got, want, rtol=1e-5, atol=1e-9)


def test_drjit_sampler_reuses_its_kernel(mi_variant, sampler):
    import drjit as dr
    import mitsuba as mi

    def run(seed: int) -> list[str]:
        # dr.copy: Dr.Jit-owned memory; an array wrapping NumPy's buffer compiles a kernel
        # that depends on that buffer's alignment, which would make this test flaky
        u = dr.copy(mi.Float(np.random.default_rng(seed).random(1000).astype(np.float32)))
        dr.eval(u)
        dr.kernel_history_clear()
        with dr.scoped_set_flag(dr.JitFlag.KernelHistory, True):
            t = sampler.sample_drjit(u)
            dr.eval(t)
        return [k["hash"] for k in dr.kernel_history() if k["type"] == dr.KernelType.JIT]

    # New sample values must give the same kernel (a hash per compiled kernel; values baked
    # in as literals would change it). Compared by hash, not cache_hit, because the disk
    # cache would hide a recompilation from an earlier test run with the same seeds. The
    # hash also takes one of two values from run to run in one process (seen in 2 of 10
    # pytest runs, 1b96.../f356..., same operation and input counts; not the values: 40
    # seeds in a row gave one hash), so four seeds must repeat a hash, which values baked
    # in as literals (four different kernels) could not.
    hashes = [run(seed) for seed in (1, 2, 3, 4)]
    assert all(len(h) == 1 for h in hashes), hashes
    assert len({h[0] for h in hashes}) < len(hashes), hashes


# -- scaling in a, gradients --------------------------------------------------------------


def test_samples_scale_exactly_as_one_over_a():
    rng = np.random.default_rng(3)
    u1, u2 = rng.random(10_000), rng.random(10_000)
    a1, a2 = 600.0, 250.0
    x1, y1 = sample_deviation(u1, u2, a1)
    x2, y2 = sample_deviation(u1, u2, a2)
    np.testing.assert_allclose(x1 * a1, x2 * a2, rtol=1e-15, atol=1e-15)
    np.testing.assert_allclose(y1 * a1, y2 * a2, rtol=1e-15, atol=1e-15)
    assert np.all(np.abs(x1) <= K_PI / a1 * (1 + 1e-15))


def test_drjit_deviation_scales_as_one_over_a_and_its_gradient(mi_variant, sampler):
    import drjit as dr
    import mitsuba as mi

    rng = np.random.default_rng(4)
    u1 = mi.Float(rng.random(4096).astype(np.float32))
    u2 = mi.Float(rng.random(4096).astype(np.float32))
    x1, _ = sampler.sample_deviation_drjit(u1, u2, 600.0)
    x2, _ = sampler.sample_deviation_drjit(u1, u2, 250.0)
    np.testing.assert_allclose(x1.numpy() * 600.0, x2.numpy() * 250.0, rtol=2e-7, atol=1e-6)

    a = mi.Float(600.0)
    dr.make_opaque(a)
    dr.enable_grad(a)
    x, y = sampler.sample_deviation_drjit(u1, u2, a)
    dr.backward(dr.sum(x) + 2.0 * dr.sum(y))
    expected = -(np.sum(x.numpy()) + 2.0 * np.sum(y.numpy())) / 600.0  # du/da = -u/a
    assert dr.grad(a)[0] == pytest.approx(expected, rel=1e-4, abs=1e-9)

    # Forward mode, per sample.
    a = mi.Float(600.0)
    dr.enable_grad(a)
    x, _ = sampler.sample_deviation_drjit(u1, u2, a)
    dr.forward(a)
    np.testing.assert_allclose(dr.grad(x).numpy(), -x.numpy() / 600.0, rtol=1e-5, atol=1e-12)


def test_drjit_sampler_passes_attached_u_through(mi_variant, sampler):
    import drjit as dr
    import mitsuba as mi

    u = mi.Float([0.1, 0.3, 0.5, 0.77])
    dr.enable_grad(u)
    t = sampler.sample_drjit(u)
    assert dr.grad_enabled(t)
    dr.forward(u)
    # dt/du = 1/pdf(t) (inverse-function rule), to the flat-cell approximation.
    want = 1.0 / sinc2_pdf(dr.detach(t).numpy())
    np.testing.assert_allclose(dr.grad(t).numpy(), want, rtol=2e-3)


# -- orientations ------------------------------------------------------------------------


def test_six_orientations():
    np.testing.assert_allclose(
        subaperture_orientations_rad(), np.deg2rad([0, 60, 120, 180, 240, 300]), atol=1e-15
    )
    b = subaperture_orientations_rad(15.0)
    assert b.shape == (6,)
    np.testing.assert_allclose(b, np.deg2rad(15.0 + 60.0 * np.arange(6)), atol=1e-15)


def test_drjit_orientation_pick(mi_variant):
    import mitsuba as mi

    s = np.array([0.0, 0.1, 1 / 6 + 1e-3, 0.5, 0.99, 0.9999999])
    got = dif.subaperture_orientation_drjit(mi.Float(s), 10.0).numpy()
    k = np.minimum(np.floor(s.astype(np.float32) * 6), 5)
    np.testing.assert_allclose(got, np.deg2rad(10.0 + 60.0 * k), atol=1e-6)


# -- bad input ---------------------------------------------------------------------------


@pytest.mark.parametrize("a", [0.0, -1.0, float("nan"), float("inf"), [600.0, -1.0]])
def test_bad_a(a):
    with pytest.raises(ValueError, match=r"sample_deviation\(\): 'a' .* must be finite and > 0"):
        sample_deviation(0.5, 0.5, a)
    with pytest.raises(ValueError, match=r"deviation_pdf\(\): 'a'"):
        deviation_pdf(0.0, 0.0, a)


def test_bad_a_drjit(mi_variant, sampler):
    import mitsuba as mi

    with pytest.raises(ValueError, match=r"sample_deviation_drjit\(\): 'a' .* got -2.0"):
        sampler.sample_deviation_drjit(mi.Float(0.5), mi.Float(0.5), -2.0)


@pytest.mark.parametrize("k", [0.0, -3.0, float("nan"), "ten"])
def test_bad_k_lobes(k):
    with pytest.raises(ValueError, match=r"Sinc2Sampler\(\): 'k_lobes' must be .*> 0"):
        Sinc2Sampler(k_lobes=k)
    with pytest.raises(ValueError, match=r"sinc2_pdf\(\): 'k_lobes'"):
        sinc2_pdf(0.0, k_lobes=k)
    with pytest.raises(ValueError, match=r"sinc2_cdf\(\): 'k_lobes'"):
        sinc2_cdf(0.0, k_lobes=k)
    with pytest.raises(ValueError, match=r"sample_deviation\(\): 'k_lobes'"):
        sample_deviation(0.5, 0.5, 600.0, k_lobes=k)


@pytest.mark.parametrize("n", [0, 16, 256, 1000.0, True])
def test_bad_n_table(n):
    with pytest.raises(ValueError, match=rf"^airr\.optics\.Sinc2Sampler\(\): n_table={n!r} must be an integer >= 257 \(table nodes\)$"):
        Sinc2Sampler(n_table=n)


def test_bad_uniform_samples(sampler):
    with pytest.raises(ValueError, match=r"Sinc2Sampler.sample\(\): 'u' must lie in \[0, 1\)"):
        sampler.sample([0.2, 1.5])
    with pytest.raises(ValueError, match=r"sample_deviation\(\): 'u2' must lie in \[0, 1\)"):
        sample_deviation(0.2, float("nan"), 600.0)


def test_bad_lattice_azimuth():
    with pytest.raises(ValueError, match=r"subaperture_orientations_rad\(\): 'lattice_azimuth_deg'"):
        subaperture_orientations_rad(float("inf"))


def test_small_table_is_still_a_valid_sampler():
    s = Sinc2Sampler(k_lobes=3.0, n_table=257)
    t = s.sample(np.linspace(0, 1, 1001))
    assert t[0] == -3 * math.pi and t[-1] == 3 * math.pi and np.all(np.diff(t) >= 0)
