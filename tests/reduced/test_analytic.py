"""Tests of the reduced (analytic) model at observation angle 0 (airr.reduced).

Tolerances are stated where they are used, with where they come from. The references are
independent of the library's numerics: scipy quadrature for the 1-D transfer functions,
the closed forms of docs/design-notes.md, section 4, torch's ``grid_sample`` for the bilinear texture,
and a literal Monte Carlo of the image formation (random lattice frame, inverse-CDF sinc²,
rejection-sampled hexagon) for the whole image.
"""
from __future__ import annotations

import math

import numpy as np
import pytest
import torch
import torch.nn.functional as F
from scipy.integrate import quad
from scipy.special import j0

from airr.reduced import (
    MAX_SHIFT,
    MEAN_SHIFT,
    AnalyticRenderer,
    ShiftDistribution,
    analytic_mtf,
    analytic_otf,
    auto_oversample,
    diffraction_cf,
    edge_normal_angle_deg,
    hexagon_shift_cdf,
    hexagon_shift_pdf,
    luminance_factor,
    psf_reach_mm,
    render_midair_analytic,
    shift_distribution_normal_incidence,
    shift_transfer,
)
from airr.reduced.gain import retro_gain_map
from airr.reduced.otf import HEX_CIRCUMRADIUS, HEX_INRADIUS, MEAN_SQUARE_SHIFT
from airr.scene import SceneConfig, edge_source_image, midair_pixel_centres_mm
from airr.scene import cell_centres_mm

F64 = torch.float64


def _small_scene(**changes) -> SceneConfig:
    """16x16 pixels of 0.2 mm, R = 50 mm: a PSF that fits a small grid (fast tests)."""
    base = dict(
        resolution=16,
        image_size_mm=3.2,
        display_size_mm=12.0,
        floating_distance_mm=20.0,
        retroreflector_distance_mm=30.0,
        source_texture_resolution=256,
    )
    base.update(changes)
    return SceneConfig(**base)


def _gain(scene: SceneConfig, mu: float) -> np.ndarray:
    """The per-pixel retro weight the reduced model applies (tests/reduced/test_gain.py)."""
    return retro_gain_map(scene, mu, dtype=F64).numpy()


def _t(x: float) -> torch.Tensor:
    return torch.tensor(x, dtype=F64)


# ------------------------------------------------------------------------------------------
# Independent references
# ------------------------------------------------------------------------------------------


def _sinc2_cf_quad(f: float, a: float, r_mm: float, k: float) -> float:
    """E[cos(2 pi f R tan(t/a))], t ~ sinc² on [-K pi, K pi], by adaptive quadrature."""
    pts = np.linspace(-k * np.pi, k * np.pi, int(8 * k * (1 + 2 * f * r_mm / a)) + 1)
    num = den = 0.0
    for lo, hi in zip(pts[:-1], pts[1:]):
        num += quad(
            lambda t: np.sinc(t / np.pi) ** 2 * np.cos(2 * np.pi * f * r_mm * np.tan(t / a)),
            lo, hi, epsabs=1e-14, epsrel=1e-12,
        )[0]
        den += quad(lambda t: np.sinc(t / np.pi) ** 2, lo, hi, epsabs=1e-14, epsrel=1e-12)[0]
    return num / den


def _bilinear(source: np.ndarray, display_mm: float, x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """The border-clamped bilinear texture at image-plane points (0 off the display)."""
    half = 0.5 * display_mm
    grid = torch.tensor(np.stack([x / half, -y / half], -1), dtype=F64).reshape(1, -1, 1, 2)
    tex = torch.as_tensor(source, dtype=F64)[None, None]
    val = F.grid_sample(tex, grid, mode="bilinear", padding_mode="border", align_corners=False)
    inside = (np.abs(x) <= half) & (np.abs(y) <= half)
    return val.reshape(x.shape).numpy() * inside


def _box_filtered_source(scene: SceneConfig, source: np.ndarray, n_sub: int = 32) -> np.ndarray:
    """Pixel averages of the bilinear source by n_sub² midpoint samples per pixel."""
    xc, yc = midair_pixel_centres_mm(scene)
    p = scene.pixel_pitch_mm
    sub = (np.arange(n_sub) + 0.5) / n_sub - 0.5
    x = xc[None, :, None, None] + p * sub[None, None, None, :]
    y = yc[:, None, None, None] - p * sub[None, None, :, None]
    x, y = np.broadcast_arrays(x, y)
    return _bilinear(source, scene.display_size_mm, x, y).mean(axis=(2, 3))


def _monte_carlo_image(scene, a, c_mm, mu, n_per_pixel, seed=0):
    """A literal simulation of the 0-degree image formation; returns (mean, standard error)."""
    rng = np.random.default_rng(seed)
    src = edge_source_image(scene)
    n, p = scene.resolution, scene.pixel_pitch_mm
    xc, yc = midair_pixel_centres_mm(scene)
    x = xc[None, :, None] + p * (rng.random((n, n, n_per_pixel)) - 0.5)
    y = yc[:, None, None] + p * (rng.random((n, n, n_per_pixel)) - 0.5)
    size = x.size
    k, r_mm = scene.k_lobes, scene.path_length_mm
    if scene.diffraction:
        tt = np.linspace(-k * np.pi, k * np.pi, 400001)
        pdf = np.sinc(tt / np.pi) ** 2
        cdf = np.concatenate([[0.0], np.cumsum(0.5 * (pdf[1:] + pdf[:-1]) * np.diff(tt))])
        cdf /= cdf[-1]
        t1 = np.interp(rng.random(size), cdf, tt)
        t2 = np.interp(rng.random(size), cdf, tt)
        beta = np.radians(scene.lattice_azimuth_deg + 60.0 * rng.integers(0, 6, size))
        u1, u2 = r_mm * np.tan(t1 / a), r_mm * np.tan(t2 / a)
        x = x + (u1 * np.cos(beta) - u2 * np.sin(beta)).reshape(x.shape)
        y = y + (u1 * np.sin(beta) + u2 * np.cos(beta)).reshape(y.shape)
    if scene.ray_shift:
        pts = rng.uniform(-HEX_CIRCUMRADIUS, HEX_CIRCUMRADIUS, (3 * size, 2))
        inside = np.ones(len(pts), bool)
        for j in range(3):  # the hexagon's three pairs of edges at distance r_i
            th = j * math.pi / 3
            inside &= np.abs(pts[:, 0] * math.cos(th) + pts[:, 1] * math.sin(th)) <= HEX_INRADIUS
        s = 2.0 * np.hypot(*pts[inside][:size].T)
        phi = rng.uniform(0.0, 2.0 * np.pi, size)
        x = x + (c_mm * s * np.cos(phi)).reshape(x.shape)
        y = y + (c_mm * s * np.sin(phi)).reshape(y.shape)
    val = _bilinear(src, scene.display_size_mm, x, y) * _gain(scene, mu)[..., None]
    return val.mean(-1), val.std(-1) / math.sqrt(n_per_pixel)


# ------------------------------------------------------------------------------------------
# Transfer functions
# ------------------------------------------------------------------------------------------


@pytest.mark.parametrize(
    "changes",
    [{}, {"diffraction": False}, {"ray_shift": False}, {"lattice_azimuth_deg": 13.0}],
)
def test_otf_is_one_at_the_origin(changes):
    scene = SceneConfig(**changes)
    otf = analytic_otf(0.0, 0.0, 600.0, 0.2, scene)
    assert otf.shape == ()
    assert float(otf) == pytest.approx(1.0, abs=1e-12)


def test_otf_broadcasts_and_follows_dtype():
    fx = torch.linspace(0.0, 2.0, 5, dtype=F64)[:, None]
    fy = torch.linspace(-1.0, 1.0, 3, dtype=F64)[None, :]
    otf = analytic_otf(fx, fy, 600.0, 0.2, SceneConfig())
    assert otf.shape == (5, 3) and otf.dtype == F64
    # point symmetry of the PSF: the OTF is even
    assert torch.allclose(otf, analytic_otf(-fx, -fy, 600.0, 0.2, SceneConfig()), atol=1e-12)


def test_small_angle_untruncated_limit_is_tri():
    """Large K and a: Phi -> tri(pi f R / a); the 2-D OTF -> the design notes' formula.

    Tolerance 3e-4: truncating at K pi removes the tail mass eps = 1/(K pi²) ≈ 1e-4 (K =
    1000), which changes the characteristic function by at most 2 eps / (1 - eps); the tan
    correction (t/a)² / 3 < 1e-4 at the truncation point weighs less.
    """
    a, k, r_mm = 2.0e5, 1000.0, 250.0
    cutoff = a / (math.pi * r_mm)
    f = torch.tensor([0.02, 0.1, 0.3, 0.5, 0.7, 0.9, 0.97], dtype=F64) * cutoff
    tri = torch.clamp(1.0 - math.pi * f * r_mm / a, min=0.0)
    assert torch.allclose(diffraction_cf(f, a, r_mm, k), tri, atol=3e-4, rtol=0)

    scene = SceneConfig(k_lobes=k, ray_shift=False, lattice_azimuth_deg=7.0)
    phi = math.radians(25.0)
    fx, fy = f * math.cos(phi), f * math.sin(phi)
    otf = analytic_otf(fx, fy, a, 0.2, scene) / torch.sinc(fx * scene.pixel_pitch_mm) / torch.sinc(
        fy * scene.pixel_pitch_mm
    )

    def tri_(x):
        return torch.clamp(1.0 - x.abs(), min=0.0)

    expected = sum(
        tri_(math.pi * f * r_mm * math.cos(phi - b) / a) * tri_(math.pi * f * r_mm * math.sin(phi - b) / a)
        for b in (math.radians(7.0 + 60.0 * j) for j in range(6))
    ) / 6.0
    assert torch.allclose(otf, expected, atol=3e-4, rtol=0)


@pytest.mark.parametrize(
    "a, r_mm, k, tol",
    [
        (600.0, 250.0, 10.0, 1e-7),  # the default lobe
        (100.0, 250.0, 10.0, 1e-7),  # K pi / a = 0.31 rad: tan matters
        (600.0, 50.0, 3.5, 2e-6),  # non-integer K: the density jumps at the cut
    ],
)
def test_diffraction_cf_matches_quadrature(a, r_mm, k, tol):
    """FFT table + Hermite lookup against scipy's adaptive quadrature (measured <= 4e-7)."""
    f = [0.0, 0.1, 0.37, 0.8, 1.5, 4.0]
    got = diffraction_cf(torch.tensor(f, dtype=F64), a, r_mm, k).numpy()
    ref = np.array([_sinc2_cf_quad(x, a, r_mm, k) for x in f])
    np.testing.assert_allclose(got, ref, atol=tol, rtol=0)


def test_shift_distribution_moments_and_support():
    dist = shift_distribution_normal_incidence()
    assert dist.weights.sum() == pytest.approx(1.0, abs=1e-14)
    mean = float((dist.s * dist.weights).sum())
    assert mean == pytest.approx(0.573, abs=5e-4)  # DESIGN: mean s ≈ 0.573 c
    assert mean == pytest.approx(MEAN_SHIFT, rel=1e-12)  # closed form
    assert float((dist.s**2 * dist.weights).sum()) == pytest.approx(MEAN_SQUARE_SHIFT, rel=1e-12)
    assert MAX_SHIFT == pytest.approx(2.0 * math.sqrt(2.0) / 3.0)
    assert dist.s.max() <= MAX_SHIFT and dist.s.max() > 0.999 * MAX_SHIFT
    assert float(hexagon_shift_cdf(MAX_SHIFT)) == 1.0
    assert float(hexagon_shift_cdf(0.99 * MAX_SHIFT)) < 1.0
    assert hexagon_shift_pdf(np.array([1.001 * MAX_SHIFT, -0.1])).tolist() == [0.0, 0.0]
    total = quad(lambda s: hexagon_shift_pdf(np.array([s]))[0], 0, MAX_SHIFT, points=[2 * HEX_INRADIUS])[0]
    assert total == pytest.approx(1.0, abs=1e-9)


def test_shift_cdf_matches_sampled_hexagon():
    """Kolmogorov-Smirnov distance of 2e5 uniform hexagon points: < 1.63/sqrt(n) (p = 1%)."""
    rng = np.random.default_rng(1)
    pts = rng.uniform(-HEX_CIRCUMRADIUS, HEX_CIRCUMRADIUS, (400_000, 2))
    inside = np.ones(len(pts), bool)
    for j in range(3):
        th = math.pi / 6 + j * math.pi / 3  # another orientation than the Monte Carlo image's
        inside &= np.abs(pts[:, 0] * math.cos(th) + pts[:, 1] * math.sin(th)) <= HEX_INRADIUS
    s = np.sort(2.0 * np.hypot(*pts[inside][:200_000].T))
    ecdf = np.arange(1, s.size + 1) / s.size
    assert np.abs(ecdf - hexagon_shift_cdf(s)).max() < 1.63 / math.sqrt(s.size)


def test_shift_transfer_matches_quadrature_and_curvature():
    w = np.array([0.0, 0.013, 0.37, 1.0, 2.71, 6.3, 15.2])  # f c, cycles

    def ref(x):
        g = lambda s: hexagon_shift_pdf(np.array([s]))[0] * j0(2 * np.pi * x * s)  # noqa: E731
        return sum(quad(g, lo, hi, limit=500, epsabs=1e-13)[0] for lo, hi in
                   ((0.0, 2 * HEX_INRADIUS), (2 * HEX_INRADIUS, MAX_SHIFT)))

    for c_mm in (1.0, 0.2):
        got = shift_transfer(torch.tensor(w / c_mm, dtype=F64), c_mm).numpy()
        np.testing.assert_allclose(got, [ref(x) for x in w], atol=1e-7, rtol=0)
    # an explicit law (the hook for a ray-shift table) goes through the same path
    dist = shift_distribution_normal_incidence(256)
    got = shift_transfer(torch.tensor(w, dtype=F64), 1.0, distribution=dist).numpy()
    np.testing.assert_allclose(got, [ref(x) for x in w], atol=1e-7, rtol=0)
    # a point mass at s0 gives J0(2 pi w s0) exactly (up to the Hermite lookup)
    point = ShiftDistribution(s=np.array([0.5]), weights=np.array([1.0]))
    got = shift_transfer(torch.tensor(w, dtype=F64), 1.0, distribution=point).numpy()
    np.testing.assert_allclose(got, j0(2 * np.pi * w * 0.5), atol=1e-7, rtol=0)
    # small f: 1 - tau ≈ (pi w)² E[s²]  (J0(x) = 1 - x²/4 + ...; the next term is 1e-4 here)
    small = 1e-2
    tau = float(shift_transfer(torch.tensor([small], dtype=F64), 1.0))
    assert (1.0 - tau) / (math.pi * small) ** 2 == pytest.approx(MEAN_SQUARE_SHIFT, rel=1e-3)


def test_blur_grows_with_path_length_and_corner_size():
    f = torch.tensor([0.5], dtype=F64)
    by_l = [float(analytic_mtf(f, 600.0, 0.2, SceneConfig(floating_distance_mm=L))) for L in (50, 100, 200, 300)]
    assert all(x > y for x, y in zip(by_l, by_l[1:])), by_l
    by_c = [float(analytic_mtf(f, 600.0, c, SceneConfig())) for c in (0.1, 0.3, 0.6, 1.0)]
    assert all(x > y for x, y in zip(by_c, by_c[1:])), by_c
    # the shift blur alone does not depend on R (docs/design-notes.md, section 1)
    shift_only = [float(analytic_mtf(f, 600.0, 0.5, SceneConfig(floating_distance_mm=L, diffraction=False)))
                  for L in (50, 300)]
    assert shift_only[0] == pytest.approx(shift_only[1], abs=1e-15)


def test_mtf_is_the_otf_along_the_edge_normal():
    scene = SceneConfig(lattice_azimuth_deg=20.0, edge_angle_deg=8.0)
    f = torch.linspace(0.0, 3.0, 13, dtype=F64)
    assert edge_normal_angle_deg(scene) == -8.0  # bright where x cos - y sin > 0
    phi = math.radians(-8.0)
    expected = analytic_otf(f * math.cos(phi), f * math.sin(phi), 600.0, 0.2, scene).abs()
    mtf = analytic_mtf(f, 600.0, 0.2, scene)
    assert torch.allclose(mtf, expected, atol=0, rtol=0)
    assert float(mtf[0]) == pytest.approx(1.0) and (mtf <= 1.0 + 1e-12).all()
    other = analytic_mtf(f, 600.0, 0.2, scene, normal_angle_deg=90.0)
    assert torch.allclose(other, analytic_otf(0.0 * f, f, 600.0, 0.2, scene).abs())


def test_otf_gradcheck():
    fx = torch.tensor([0.1, 0.4, 0.9, 2.0], dtype=F64)
    fy = torch.tensor([0.05, -0.3, 0.2, 1.0], dtype=F64)
    scene = SceneConfig(lattice_azimuth_deg=11.0)
    a = _t(600.0).requires_grad_()
    c = _t(0.3).requires_grad_()
    assert torch.autograd.gradcheck(lambda a_, c_: analytic_otf(fx, fy, a_, c_, scene), (a, c))
    k35 = SceneConfig(k_lobes=3.5)  # the moving truncation point carries a gradient
    assert torch.autograd.gradcheck(lambda a_: analytic_otf(fx, fy, a_, 0.3, k35), (a,))


# ------------------------------------------------------------------------------------------
# The image
# ------------------------------------------------------------------------------------------


def _box_filtered_1d(values: np.ndarray, extent_mm: float, lo_mm: float, pitch_mm: float, n: int) -> np.ndarray:
    """Averages of the clamped linear interpolant over n cells, by 20000 midpoints each."""
    centres = cell_centres_mm(extent_mm, values.size)
    x = lo_mm + pitch_mm * (np.arange(n)[:, None] + (np.arange(20000)[None, :] + 0.5) / 20000)
    return np.interp(x, centres, values).mean(axis=1)  # np.interp clamps at the ends


def test_no_blur_is_the_box_filtered_bilinear_source():
    """Diffraction and shift off: exact pixel averages of the bilinear texture.

    A random non-square rank-2 source S = sum_k u_k v_k^T, whose border clamp zone reaches
    into the ROI; the bilinear texture of a rank-2 source is the sum of products of 1-D
    linear interpolants, so the reference is exact up to the 1-D midpoint rule (< 1e-9).
    """
    rng = np.random.default_rng(0)
    scene = _small_scene(display_size_mm=3.25, diffraction=False, ray_shift=False)
    u, v = rng.random((2, 37)), rng.random((2, 53))  # rows (along -y), columns (along +x)
    source = u.T @ v
    half, p = 0.5 * scene.image_size_mm, scene.pixel_pitch_mm
    ref = sum(
        np.outer(_box_filtered_1d(u[k], 3.25, -half, p, 16), _box_filtered_1d(v[k], 3.25, -half, p, 16))
        for k in range(2)
    )
    factor = _gain(scene, 0.7)
    img = render_midair_analytic(scene, 600.0, 0.2, 0.7, source=torch.tensor(source, dtype=F64))
    assert img.shape == (16, 16) and img.dtype == F64
    np.testing.assert_allclose(img.numpy(), ref * factor, atol=1e-9, rtol=0)
    # the FFT path with a vanishing PSF (tiny c; huge a) gives the same image
    tiny = render_midair_analytic(scene.replace(ray_shift=True), 600.0, 1e-6, 0.7,
                                  source=torch.tensor(source, dtype=F64))
    np.testing.assert_allclose(tiny.numpy(), img.numpy(), atol=1e-8, rtol=0)
    narrow = render_midair_analytic(scene.replace(diffraction=True), _t(1e6), 0.2, 0.7,
                                    source=torch.tensor(source, dtype=F64))
    np.testing.assert_allclose(narrow.numpy(), img.numpy(), atol=1e-5 * factor.max(), rtol=0)
    # and a general (full-rank) source against 2-D midpoint sampling (64² per pixel, whose
    # error at the texture's kinks, ~ (p/64)² |slope jump| / (8 p) per kink, reaches ~1e-4)
    full = rng.random((37, 53))
    img = render_midair_analytic(scene, 600.0, 0.2, 0.7, source=torch.tensor(full, dtype=F64))
    np.testing.assert_allclose(img.numpy(), _box_filtered_source(scene, full, 64) * factor,
                               atol=3e-4 * factor.max(), rtol=0)


def test_default_source_is_the_renderers_edge_texture():
    scene = _small_scene(diffraction=False, ray_shift=False, edge_angle_deg=-12.0)
    src = edge_source_image(scene)
    ref = _box_filtered_source(scene, src, 64) * _gain(scene, 0.9)
    img = render_midair_analytic(scene, 600.0, 0.2, 0.9)
    assert img.dtype == torch.float32
    np.testing.assert_allclose(img.double().numpy(), ref, atol=1e-4, rtol=0)
    # the explicit source gives the same image
    same = render_midair_analytic(scene, 600.0, 0.2, 0.9, source=torch.tensor(src))
    assert torch.equal(img, same)


@pytest.mark.parametrize(
    "changes",
    [{}, {"effective_area": False}, {"eta": 1.6, "bs_reflectance": 0.3, "bs_transmittance": 0.6}],
)
def test_luminance_far_from_the_edge(changes):
    """Bright and dark sides beyond the PSF's reach: level * R_bs T_bs mu A0 (1 - F0)², with
    the area fraction and Fresnel term of each pixel's camera ray (within 0.2 % of A0, F0)."""
    scene = SceneConfig(**changes)
    a, c_mm, mu = 5000.0, 0.2, 0.8
    # oversample=1: far from the edge the sampling error is < 1e-5 (module docstring)
    img = render_midair_analytic(scene, a, c_mm, mu, oversample=1).double().numpy()
    f0 = ((scene.eta - 1.0) / (scene.eta + 1.0)) ** 2
    a0 = 1.0 if changes.get("effective_area") is False else 2.0 / 3.0
    factor = scene.bs_reflectance * scene.bs_transmittance * mu * a0 * (1.0 - f0) ** 2
    xc, yc = midair_pixel_centres_mm(scene)
    th = math.radians(scene.edge_angle_deg)
    dist = xc[None, :] * math.cos(th) - yc[:, None] * math.sin(th)
    margin = psf_reach_mm(scene, a, c_mm) + scene.pixel_pitch_mm + scene.display_size_mm / 2048
    gain = _gain(scene, mu)
    np.testing.assert_allclose(gain / factor, 1.0, rtol=0, atol=2e-3)
    bright, dark = (img / gain)[dist > margin], (img / gain)[dist < -margin]
    assert bright.size > 500 and dark.size > 500
    np.testing.assert_allclose(bright / scene.bright_level, 1.0, rtol=0, atol=1e-3)
    np.testing.assert_allclose(dark / scene.dark_level, 1.0, rtol=0, atol=1e-3)


@pytest.mark.slow
def test_matches_independent_monte_carlo():
    """A literal simulation (random frame, sinc² by inverse CDF, hexagon by rejection).

    Per pixel z = (MC - model) / standard error. For 256 independent pixels mean(z²) is
    about 1 +- 0.09; the sinc² tails make the standard error itself noisy, so allow < 1.6.
    The same test with c = 0.4 instead of 0.3 in the model gives mean(z²) ≈ 12.
    """
    scene = _small_scene(lattice_azimuth_deg=17.0)
    mc, se = _monte_carlo_image(scene, 600.0, 0.3, 0.8, 8000, seed=2)
    model = render_midair_analytic(scene, _t(600.0), 0.3, 0.8).numpy()
    z = (mc - model) / se
    assert (z**2).mean() < 1.6
    assert abs(z.mean()) < 0.3


def test_gradcheck_image():
    """Float64 gradcheck in a, c_mm, mu and three source texels (4 random projections)."""
    scene = _small_scene(source_texture_resolution=64)
    base = torch.as_tensor(edge_source_image(scene), dtype=F64)
    rows = torch.tensor([30, 33, 36])
    cols = torch.tensor([31, 34, 28])
    probe = torch.randn(4, 16, 16, dtype=F64, generator=torch.Generator().manual_seed(0))

    def fn(a, c, mu, texels):
        src = base.index_put((rows, cols), texels)
        img = render_midair_analytic(scene, a, c, mu, source=src, oversample=1)
        return (probe * img).sum(dim=(1, 2))

    args = (
        _t(600.0).requires_grad_(),
        _t(0.3).requires_grad_(),
        _t(0.8).requires_grad_(),
        torch.tensor([0.3, 0.6, 0.9], dtype=F64, requires_grad=True),
    )
    assert torch.autograd.gradcheck(fn, args)


def test_module_agrees_with_function():
    scene = _small_scene()
    module = AnalyticRenderer(700.0, 0.25, 0.6)
    assert float(module.a.detach()) == pytest.approx(700.0, rel=1e-6)
    assert float(module.c_mm.detach()) == pytest.approx(0.25, rel=1e-6)
    assert float(module.mu.detach()) == pytest.approx(0.6, rel=1e-6)
    img = module(scene)
    ref = render_midair_analytic(scene, 700.0, 0.25, 0.6)
    assert img.shape == (16, 16) and img.dtype == torch.float32
    torch.testing.assert_close(img, ref, rtol=1e-5, atol=1e-6)
    img.sum().backward()
    for p in (module.log_a, module.log_c_mm, module.logit_mu):
        assert p.grad is not None and torch.isfinite(p.grad) and p.grad != 0


def test_dtype_follows_the_inputs():
    scene = _small_scene(resolution=8, image_size_mm=1.6)
    assert render_midair_analytic(scene, 600.0, 0.2, 0.8).dtype == torch.float32
    img64 = render_midair_analytic(scene, _t(600.0), 0.2, 0.8)
    assert img64.dtype == F64 and img64.shape == (8, 8)
    src64 = torch.as_tensor(edge_source_image(scene), dtype=F64)
    assert render_midair_analytic(scene, 600.0, 0.2, 0.8, source=src64).dtype == F64
    img32 = render_midair_analytic(scene, 600.0, 0.2, 0.8)
    torch.testing.assert_close(img32.double(), img64, rtol=0, atol=1e-6)


def test_auto_oversample_follows_the_psf_reach():
    scene = SceneConfig()
    assert auto_oversample(scene, psf_reach_mm(scene, 600.0, 0.2)) == 2
    assert auto_oversample(scene.replace(diffraction=False), psf_reach_mm(scene.replace(diffraction=False), 600.0, 0.2)) == 7
    reach = psf_reach_mm(scene, 600.0, 0.2)
    h = scene.path_length_mm * math.tan(10 * math.pi / 600.0)
    assert reach == pytest.approx(h * (math.cos(math.radians(60)) + math.sin(math.radians(60))) + 0.2 * MAX_SHIFT)


# ------------------------------------------------------------------------------------------
# Bad input
# ------------------------------------------------------------------------------------------


@pytest.mark.parametrize(
    "kwargs, match",
    [
        (dict(a=float("nan")), r"a=nan out of range; allowed: a finite number > 0"),
        (dict(a=-3.0), r"a=-3.0 out of range; allowed: a finite number > 0"),
        (dict(a=20.0), r"a=20.0 out of range for k_lobes=10.0; allowed: a > 2 \* k_lobes \(= 20\)"),
        (dict(c_mm=0.0), r"c_mm=0.0 out of range; allowed: a finite number > 0"),
        (dict(c_mm=torch.tensor(float("nan"))), r"c_mm=nan out of range"),
        (dict(mu=1.5), r"mu=1.5 out of range; allowed: 0 <= mu <= 1"),
        (dict(mu=-0.1), r"mu=-0.1 out of range; allowed: 0 <= mu <= 1"),
        (dict(a=torch.ones(2)), r"a must be a scalar"),
        (dict(source=torch.ones(4, 4, 3)), r"source of shape \(4, 4, 3\) is not allowed; allowed: a 2-D"),
        (dict(oversample=0), r"oversample=0 must be None or an integer >= 1$"),
        (dict(oversample=2.0), r"oversample=2\.0 must be None or an integer >= 1$"),
        (dict(scene=_small_scene(observation_angle_deg=10.0)),
         r"scene.observation_angle_deg=10.0 is not allowed; the reduced model is valid only at "
         r"observation_angle_deg=0 \(oblique views need the renderer, airr.render_midair\)"),
        (dict(scene=_small_scene(source_image="capture.png")), r"scene.source_image='capture.png' is set"),
        (dict(scene=SceneConfig(floating_distance_mm=300.0), a=60.0), r"the PSF reaches 355.1 mm .* which needs a \d+² grid at oversample=2; allowed: at most 4096"),
    ],
)
def test_render_bad_input(kwargs, match):
    args = dict(scene=_small_scene(), a=600.0, c_mm=0.2, mu=0.8)
    args.update(kwargs)
    scene = args.pop("scene")
    with pytest.raises(ValueError, match=r"^airr\.reduced\.render_midair_analytic\(\): " + match):
        render_midair_analytic(scene, **args)


def test_otf_mtf_and_module_bad_input():
    with pytest.raises(ValueError, match=r"^airr\.reduced\.analytic_otf\(\): a=0\.0 out of range"):
        analytic_otf(0.1, 0.0, 0.0, 0.2, SceneConfig())
    with pytest.raises(ValueError, match=r"^airr\.reduced\.analytic_otf\(\): c_mm=-1\.0 out of range"):
        analytic_otf(0.1, 0.0, 600.0, -1.0, SceneConfig())
    with pytest.raises(ValueError, match=r"^airr\.reduced\.analytic_mtf\(\): scene\.observation_angle_deg=5\.0"):
        analytic_mtf(torch.tensor([0.1]), 600.0, 0.2, SceneConfig(observation_angle_deg=5.0))
    with pytest.raises(ValueError, match=r"^airr\.reduced\.analytic_mtf\(\): a=nan out of range"):
        analytic_mtf(torch.tensor([0.1]), float("nan"), 0.2, SceneConfig())
    with pytest.raises(ValueError, match=r"^airr\.reduced\.AnalyticRenderer\(\): mu=1\.0 out of range; allowed: 0 < mu < 1"):
        AnalyticRenderer(600.0, 0.2, 1.0)
    with pytest.raises(ValueError, match=r"^airr\.reduced\.AnalyticRenderer\(\): a=-1\.0 out of range"):
        AnalyticRenderer(-1.0, 0.2, 0.5)
    with pytest.raises(ValueError, match=r"^SceneConfig: eta=0\.5 must be a finite number > 1$"):
        analytic_otf(0.1, 0.0, 600.0, 0.2, SceneConfig(eta=0.5))
