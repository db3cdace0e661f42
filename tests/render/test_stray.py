"""airr.render.stray: the stray paths' MTF effect, measured with a stated noise floor."""
from __future__ import annotations

import numpy as np
import pytest

import airr
from airr.render.stray import StrayEffect, stray_path_effect, surface_reflection_effect

#: The notebook scenes' geometry (d_rr = 400 mm), a smaller view so that the test is quick.
SCENE = airr.SceneConfig(floating_distance_mm=50.0, retroreflector_distance_mm=400.0, image_size_mm=6.4,
                         resolution=64, dark_level=0.1)
A, C_MM, MU = 1400.0, 0.5, 0.85


@pytest.mark.slow
def test_common_random_numbers_resolve_what_the_stray_render_cannot():
    """Same seeds, a quarter of the stray samples: the surface ghost's effect by common random
    numbers has a floor several times below the plain stray-path render's; the two agree on the
    light the stray paths add (at 0 degrees the other beam-splitter branch adds only ~0.15 %;
    the stray render's luminance SE here is ~0.2 %), and the surface reflection's MTF change
    is far below the ablation tolerance (0.01). Renders are deterministic per seed."""
    seeds = range(4)
    crn = surface_reflection_effect(SCENE, A, C_MM, MU, seeds=seeds, spp=64, term_spp=64, margin_mm=1.0)
    plain = stray_path_effect(SCENE, A, C_MM, MU, seeds=seeds, spp=64, term_spp=256, margin_mm=1.0)
    assert crn.term == "surface reflection" and plain.term == "stray paths"
    assert crn.frequencies[-1] == pytest.approx(1.0) and crn.delta.shape == crn.frequencies.shape
    assert crn.noise_floor < plain.noise_floor / 3, (crn.noise_floor, plain.noise_floor)
    assert crn.luminance_change == pytest.approx(0.016, abs=0.003)  # the ghost's light
    assert plain.luminance_change == pytest.approx(crn.luminance_change + 0.0015, abs=0.004)
    assert crn.bound() < 0.01 and abs(crn.d_mean) < 0.003


def test_resolved_and_bound():
    f = np.linspace(0.0, 1.0, 5)
    e = StrayEffect("t", f, np.array([0, 0.01, -0.03, 0.0, 0.0]), np.array([0, 0.001, 0.004, 0.02, 0.0]),
                    0.0, 0.0, 0.0, 0.0, (0, 1), 1, 1, 0.0)
    assert e.max_abs_delta == pytest.approx(0.03) and e.noise_floor == pytest.approx(0.02)
    assert not e.resolved()  # 0.03 is not above 2 x 0.02
    assert e.resolved(factor=1.0)
    assert e.bound() == pytest.approx(0.04)  # the 0.02 SE at f = 0.75: 0 + 2 x 0.02


def test_bad_arguments():
    with pytest.raises(ValueError, match=r"surface_reflection_effect\(\): seeds=\(0,\): at least 2"):
        surface_reflection_effect(SCENE, A, C_MM, MU, seeds=[0])
    with pytest.raises(ValueError, match=r"stray_path_effect\(\): seeds=\(0, 1, 2\): an even number"):
        stray_path_effect(SCENE, A, C_MM, MU, seeds=range(3))
    with pytest.raises(ValueError, match=r"term_spp=0 must be an integer >= 1"):
        surface_reflection_effect(SCENE, A, C_MM, MU, term_spp=0)


@pytest.mark.slow
def test_surface_ghost_is_part_of_eq8_at_0_degrees_only():
    """The ghost's share of the luminance ratio (bright region 2 mm from the edge), measured
    at 64² px with 4 x 1024 spp: 1.61 % at 0 deg, 0.022 % at 20 deg, 0.055 % at 40 deg
    (L = 50 mm, d_rr = 400 mm). Here 32² px at 256 spp: the ratio's noise is ~0.5 % of the
    ghost's, so the bounds are the physics' (0 deg: a veil that does not cancel; oblique: the
    specular ray misses the display), not the noise's."""
    from airr.render.luminance import bright_mask, luminance_ratio
    from airr.render.stray import surface_ghost_ratio

    shares = {}
    for angle, (a, mu) in {0.0: (1400.0, 0.85), 20.0: (1280.0, 0.81), 40.0: (1000.0, 0.70)}.items():
        scene = airr.SceneConfig(floating_distance_mm=50.0, retroreflector_distance_mm=400.0, resolution=32,
                                 observation_angle_deg=angle)
        src = airr.render_source(scene, spp=16).numpy()
        mask = bright_mask(src, scene.pixel_pitch_mm)
        image = luminance_ratio(airr.render_midair(scene, a, 0.5, mu, spp=64).numpy(), src, mask)
        ghost = surface_ghost_ratio(scene, src, mask, spp=256)
        assert surface_ghost_ratio(scene, src, mask, spp=256) == ghost  # cached
        shares[angle] = ghost / (image + ghost)
    assert 0.013 < shares[0.0] < 0.019, shares
    assert shares[20.0] < 0.001 and shares[40.0] < 0.001, shares


@pytest.mark.slow  # 4 x 1024 spp of reference (~25 s); the quick path keeps the smoothing's synthetic checks
def test_a_ghost_render_is_smoothed_to_its_veil():
    """A real ghost render (64² px, 256 spp) is mostly Monte Carlo noise about a smooth veil:
    the polynomial's residual is the render's noise (excess about 1), the smoothed ghost is as
    close to a 16x-more-sampled render as that render's own noise allows, and two seeds'
    smoothed ghosts agree better than that."""
    from airr.render.stray import GHOST_EXCESS_LIMIT, GHOST_SEED_OFFSET, smooth_ghost, surface_ghost

    scene = SCENE.replace(dark_level=0.02)
    lo = surface_ghost(scene, spp=256, seed=GHOST_SEED_OFFSET)
    hi = np.mean([surface_ghost(scene, spp=1024, seed=GHOST_SEED_OFFSET + 1 + k) for k in range(4)], axis=0)
    s = smooth_ghost(lo)
    assert s.smoothed and 0.8 < s.excess < GHOST_EXCESS_LIMIT, s.excess
    assert s.image.shape == lo.shape and abs(s.image.mean() / lo.mean() - 1.0) < 1e-9  # least squares keeps the mean
    # lo - hi holds both renders' noise, 1 + 1/16 of lo's variance; hi's own is 1/17 of it, and
    # the smoothed ghost is that close to hi: what the polynomial leaves is within hi's noise
    hi_noise2 = np.mean((lo - hi) ** 2) / 17.0
    assert np.mean((s.image - hi) ** 2) < 1.5 * hi_noise2, (np.mean((s.image - hi) ** 2), hi_noise2)
    other = smooth_ghost(surface_ghost(scene, spp=256, seed=GHOST_SEED_OFFSET + 9)).image
    assert np.sqrt(np.mean((other - s.image) ** 2)) < np.sqrt(hi_noise2)  # two seeds' veils agree


def test_smooth_ghost_keeps_a_ghost_with_structure_and_names_bad_input():
    from airr.render.stray import smooth_ghost

    rng = np.random.default_rng(3)
    y, x = np.mgrid[0:48, 0:48] / 47.0
    veil = 1.0 + 0.3 * x - 0.1 * y**2
    noisy = veil + 0.05 * rng.standard_normal(veil.shape)
    s = smooth_ghost(noisy)
    assert s.smoothed and np.sqrt(np.mean((s.image - veil) ** 2)) < 0.01
    step = noisy + 0.5 * (x > 0.5)  # a sharp reflection: no polynomial follows it
    k = smooth_ghost(step)
    assert not k.smoothed and k.excess > 2.0 and np.array_equal(k.image, step)
    flat = smooth_ghost(np.full((8, 8), 2.0))  # noise-free: returned as it is
    assert not flat.smoothed and np.all(flat.image == 2.0)
    with pytest.raises(ValueError, match=r"smooth_ghost: expected an \(H, W\) image"):
        smooth_ghost(np.zeros(16))
    with pytest.raises(ValueError, match="degree must be >= 0"):
        smooth_ghost(noisy, degree=-1)


def test_smooth_ghost_error_draws_match_the_polynomials_own_error():
    """The polynomial is linear least squares, so its error is the render's noise projected on
    its basis; error_draws must scatter as much as smooth_ghost's result does over noise draws
    (a draw of the wrong size, e.g. the raw noise or none, fails by far)."""
    from airr.render.stray import smooth_ghost

    rng = np.random.default_rng(11)
    y, x = np.mgrid[0:32, 0:32] / 31.0
    veil = 1.0 + 0.3 * x - 0.1 * y**2
    sigma = 0.05
    errors = np.stack([smooth_ghost(veil + sigma * rng.standard_normal(veil.shape)).image - veil for _ in range(300)])
    s = smooth_ghost(veil + sigma * rng.standard_normal(veil.shape))
    assert s.noise_variance == pytest.approx(sigma**2, rel=0.1)
    draws = s.error_draws(300, seed=5)
    assert draws.shape == (300, 32, 32)
    sd_true, sd_draws = errors.std(axis=0), draws.std(axis=0)
    assert np.mean(sd_draws) == pytest.approx(np.mean(sd_true), rel=0.12)
    # the error is smooth: its x-gradient across the field (what moves an edge's MTF) scatters alike
    slope_true = (errors[:, :, -1] - errors[:, :, 0]).mean(axis=1).std()
    slope_draws = (draws[:, :, -1] - draws[:, :, 0]).mean(axis=1).std()
    assert slope_draws == pytest.approx(slope_true, rel=0.2)
    kept = smooth_ghost(veil + 0.5 * (x > 0.5) + sigma * rng.standard_normal(veil.shape))
    assert not kept.smoothed and not np.any(kept.error_draws(4))  # a kept render: no polynomial error
