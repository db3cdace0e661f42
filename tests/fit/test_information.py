"""The image-level Cramer-Rao bound (airr.fit.information)."""
from __future__ import annotations

import math
import pathlib

import cv2
import numpy as np
import pytest
import torch
import yaml

from airr.data.manifest import Capture, Dataset
from airr.data.synth import NoiseConfig
from airr.fit import CramerRaoBound, cramer_rao
from airr.fit.information import (
    CaptureNoise,
    bound_from_fisher,
    capture_model,
    cramer_rao_plan,
    measure_noise,
)
from airr.reduced import render_midair_analytic
from airr.scene import SceneConfig

from tests.helpers import relative_error

# A small 0-degree configuration: 32 px of 0.2 mm, the airr-synth sheet distance.
SCENE = SceneConfig(retroreflector_distance_mm=400.0, image_size_mm=6.4, resolution=32)
TRUTH = {"a": 1400.0, "c_mm": 0.5, "mu": 0.85}
OS = 1  # one cell per pixel: the wide diffraction PSF needs no more (reduced model docstring)


def _scene(d: float) -> SceneConfig:
    return SCENE.replace(floating_distance_mm=d)


@pytest.mark.slow
def test_jacobian_matches_central_differences():
    # The a and c columns are forward-mode autograd; the mu column is image / mu. Central
    # differences on the same fixed grid (oversample held), step 1e-3 relative: truncation
    # error ~1e-6 relative, far below the 1e-4 tolerance; floor 1e-3 of the column's max.
    sc = _scene(50.0)
    m = capture_model(sc, **TRUTH, monte_carlo=False, oversample=OS)
    assert m.jacobian.shape == (32 * 32, 3) and m.jacobian.dtype == torch.float64

    def render(**kw):
        p = {**TRUTH, **kw}
        return render_midair_analytic(
            sc, torch.tensor(p["a"], dtype=torch.float64), torch.tensor(p["c_mm"], dtype=torch.float64), p["mu"], oversample=OS
        ).reshape(-1)

    for j, name in enumerate(("a", "c_mm", "mu")):
        h = 1e-3 * TRUTH[name]
        fd = (render(**{name: TRUTH[name] + h}) - render(**{name: TRUTH[name] - h})) / (2 * h)
        col = m.jacobian[:, j]
        err = float((col - fd).abs().max() / col.abs().max().clamp(min=1e-30))
        assert err < 1e-4, (name, err)
        assert float(col.abs().max()) > 0, name


@pytest.mark.slow
def test_fisher_is_weighted_jacobian_product_and_adds_over_captures():
    noise = CaptureNoise(shot_variance_per_level=5e-5, floor_variance=1e-7)
    m1 = capture_model(_scene(50.0), **TRUTH, monte_carlo=False, oversample=OS)
    info = m1.information(noise)
    var = 5e-5 * m1.image.reshape(-1) + 1e-7
    expected = (m1.jacobian / var[:, None]).T @ m1.jacobian
    assert torch.allclose(info.fisher, expected, rtol=1e-12)
    assert torch.allclose(info.fisher, info.fisher.T, rtol=1e-12)
    plan = cramer_rao_plan(SCENE, [50.0, 250.0], **TRUTH, noise=noise, oversample=OS)
    assert len(plan.captures) == 2
    assert torch.allclose(plan.fisher, plan.captures[0].fisher + plan.captures[1].fisher, rtol=1e-12)
    assert torch.allclose(plan.captures[0].fisher, info.fisher, rtol=1e-12)
    # the covariance is the inverse of the information
    eye = plan.fisher @ plan.covariance
    assert torch.allclose(eye, torch.eye(3, dtype=torch.float64), atol=1e-6)
    assert plan.names == ("a", "c_mm", "mu")
    for n in plan.names:
        assert plan.sigma[n] == pytest.approx(math.sqrt(float(plan.covariance[plan.names.index(n), plan.names.index(n)])))
        assert plan.relative[n] == pytest.approx(plan.sigma[n] / TRUTH[n])
    assert plan.captures[0].blur_ratio == pytest.approx(0.5 * 1400 / (math.pi * 450.0))


@pytest.mark.slow
def test_shot_limited_bound_scales_as_one_over_root_exposure():
    # Known answer: with shot noise only, k times the photons divides every variance by k,
    # so the information grows k-fold and every sigma shrinks by sqrt(k).
    noise = NoiseConfig(read_noise_e=0.0, photons_at_bright=20000.0)
    b1 = cramer_rao_plan(SCENE, [50.0, 150.0], **TRUTH, noise=noise, oversample=OS)
    b4 = cramer_rao_plan(SCENE, [50.0, 150.0], **TRUTH, noise=noise, exposures=[4.0, 4.0], oversample=OS)
    for n in b1.names:
        # quantisation (a 16-bit step, kept by the exposure) is 1e-4 of the shot variance
        assert b4.sigma[n] == pytest.approx(b1.sigma[n] / 2.0, rel=2e-3), n


@pytest.mark.slow
def test_more_distances_lower_sigma_c():
    noise = NoiseConfig()
    one = cramer_rao_plan(SCENE, [50.0, 250.0], **TRUTH, noise=noise, oversample=OS)
    two = cramer_rao_plan(SCENE, [50.0, 150.0, 250.0], **TRUTH, noise=noise, oversample=OS)
    assert two.sigma["c_mm"] < one.sigma["c_mm"]
    assert two.sigma["a"] < one.sigma["a"]


def test_camera_noise_model_of_airr_synth():
    # var = B I / P + (B r / P)^2 + (B / (g P))^2 / 12 in decoded units (airr.data.synth.expose)
    cfg = NoiseConfig(photons_at_bright=1000.0, read_noise_e=5.0, bits=12, black_level=64, headroom=0.5)
    n = CaptureNoise.from_camera(cfg, bright_level=2.0, gain_times_photons=1500.0)
    assert n.shot_variance_per_level == pytest.approx(2.0 / 1000.0)
    assert n.floor_variance == pytest.approx((2.0 * 5.0 / 1000.0) ** 2 + (2.0 / 1500.0) ** 2 / 12)
    img = torch.tensor([0.0, 1.0, 2.0], dtype=torch.float64)
    assert torch.allclose(n.variance(img), 2e-3 * img + n.floor_variance)
    off = CaptureNoise.from_camera(NoiseConfig(shot_noise=False), 1.0)
    assert off.shot_variance_per_level == 0.0


def test_camera_noise_matches_simulated_expose():
    # The variance model against airr.data.synth.expose itself on a flat level.
    from airr.data.synth import expose

    cfg = NoiseConfig(photons_at_bright=2000.0, read_noise_e=4.0, bits=16)
    gain = cfg.headroom * (2**16 - 1 - cfg.black_level) / cfg.photons_at_bright
    scale = (65535 - cfg.black_level) * 1.0 / (gain * cfg.photons_at_bright)
    rng = np.random.default_rng(3)
    level = np.full(200_000, 0.3)
    codes = expose(level, cfg, gain, 1.0, rng).astype(np.float64)
    decoded = scale * (codes - cfg.black_level) / (65535 - cfg.black_level)
    n = CaptureNoise.from_camera(cfg, 1.0, gain_times_photons=gain * cfg.photons_at_bright)
    predicted = float(n.variance(torch.tensor(0.3)))
    # 200k samples: the sample variance's relative standard error is sqrt(2/N) = 0.3 %
    assert relative_error(float(decoded.var()), predicted, 1e-30) < 0.015


@pytest.mark.slow
def test_monte_carlo_variance_is_zero_on_flat_regions_and_positive_at_the_edge():
    m = capture_model(_scene(50.0), **TRUTH, monte_carlo=True, oversample=OS)
    mc = m.mc_variance
    assert mc is not None and mc.shape == (32, 32)
    top = float(mc.max())
    assert top > 0
    # flat corners: the PSF (reach ~10 mm) still touches the edge from 3 mm away, but the
    # sample variance there is a tiny fraction of the edge's
    assert float(mc.min()) > -1e-9 * top
    edge_col = int(m.image[16].sub(0.5 * (m.image[16].min() + m.image[16].max())).abs().argmin())
    assert float(mc[16, edge_col]) > 0.5 * top


def _write_dataset(root: pathlib.Path, images: dict[float, np.ndarray], generator: dict | None, angle: float = 0.0):
    root.mkdir(parents=True, exist_ok=True)
    entries = []
    scale = 1.25  # full code 65535 decodes to 1.25 luminance units
    for d, img in images.items():
        codes = np.clip(np.rint(img / scale * 65535), 0, 65535).astype(np.uint16)
        name = f"m{int(d)}.png"
        cv2.imwrite(str(root / name), codes)
        entries.append({"file": name, "kind": "midair", "floating_distance_mm": d, "observation_angle_deg": angle,
                        "pixel_pitch_mm": 0.2, "encoding": "linear", "scale": scale})
    src = np.where(np.arange(32)[None, :] < 16, 0.1, 1.0) * np.ones((32, 1))
    cv2.imwrite(str(root / "s.png"), np.rint(src / scale * 65535).astype(np.uint16))
    entries.append({"file": "s.png", "kind": "source", "observation_angle_deg": angle, "pixel_pitch_mm": 0.2,
                    "encoding": "linear", "scale": scale})
    scene = {"retroreflector_distance_mm": 400.0, "image_size_mm": 6.4, "resolution": 32}
    doc = {"version": 1, "scene": scene, "images": entries}
    if generator is not None:
        doc["generator"] = generator
    (root / "manifest.yaml").write_text(yaml.safe_dump(doc))


@pytest.mark.slow
def test_cramer_rao_reads_the_manifest_noise(tmp_path):
    from airr.data import load_dataset

    imgs = {d: render_midair_analytic(_scene(d), 1400.0, 0.5, 0.85, oversample=OS).numpy() for d in (50.0, 150.0)}
    gen = {"tool": "airr-synth", "spp": 64, "noise": {"photons_at_bright": 5000.0, "read_noise_e": 2.0},
           "gain_counts_per_electron": 2.0}
    _write_dataset(tmp_path / "ds", imgs, gen)
    b = cramer_rao(tmp_path / "ds", **TRUTH, oversample=OS)
    assert isinstance(b, CramerRaoBound) and b.noise_origin == "manifest"
    assert [c.floating_distance_mm for c in b.captures] == [50.0, 150.0]
    assert b.captures[0].noise.spp == 64
    assert b.captures[0].noise.shot_variance_per_level == pytest.approx(1.0 / 5000.0)
    # Monte Carlo noise only adds variance: the bound without it is tighter
    no_mc = cramer_rao(load_dataset(tmp_path / "ds"), **TRUTH, monte_carlo=False, oversample=OS)
    assert no_mc.sigma["c_mm"] < b.sigma["c_mm"]
    # the same as a plan with the same camera
    plan = cramer_rao_plan(SCENE, [50.0, 150.0], **TRUTH, noise=b.captures[0].noise, oversample=OS)
    assert plan.sigma["c_mm"] == pytest.approx(b.sigma["c_mm"], rel=1e-9)


@pytest.mark.slow
def test_cramer_rao_measures_noise_without_manifest_fields(tmp_path):
    # Noisy captures with a known variance model; no generator block: measured from the
    # flat regions. 6 images of 128 px flat halves give ~20k pixel pairs: the slope is
    # found within 10 %.
    rng = np.random.default_rng(0)
    shot, floor = 2e-4, 4e-6
    imgs = []
    for k in range(6):
        base = np.where(np.arange(128)[None, :] < 64, 0.1 + 0.05 * k, 0.9 - 0.05 * k) * np.ones((128, 1))
        imgs.append(torch.from_numpy(base + rng.normal(0, 1, base.shape) * np.sqrt(shot * base + floor)))
    n = measure_noise(imgs)
    assert n.origin == "measured" and n.spp is None
    assert n.shot_variance_per_level == pytest.approx(shot, rel=0.1)
    assert n.floor_variance == pytest.approx(floor, abs=2e-6)
    small = {50.0: render_midair_analytic(_scene(50.0), 1400.0, 0.5, 0.85, oversample=OS).numpy()}
    _write_dataset(tmp_path / "ds", small, None)
    b = cramer_rao(tmp_path / "ds", **TRUTH, oversample=OS)
    assert b.noise_origin == "measured"  # 16-bit quantisation only: a tiny, measured floor
    assert all(math.isfinite(s) for s in b.sigma.values())


def test_summary_says_when_a_parameter_is_not_pinned_down():
    f = torch.diag(torch.tensor([1.0, 1.0 / 0.4**2, 1e8], dtype=torch.float64))
    b = bound_from_fisher(f, {"a": 1000.0, "c_mm": 0.5, "mu": 0.8})
    assert b.sigma["c_mm"] == pytest.approx(0.4)
    assert not b.identified("c_mm") and b.identified("a")
    text = b.summary().splitlines()
    assert "not pinned down" in text[1] and "not pinned down" not in text[0]
    singular = bound_from_fisher(torch.ones(3, 3, dtype=torch.float64), {"a": 1000.0, "c_mm": 0.5, "mu": 0.8})
    assert all(math.isinf(s) for s in singular.sigma.values())


@pytest.mark.parametrize(
    "kw, needle",
    [
        ({"a": -5.0}, "airr.fit.cramer_rao(): a=-5.0 must be a finite number > 0 (1/rad)"),
        ({"c_mm": 0.0}, "airr.fit.cramer_rao(): c_mm=0.0 must be a finite number > 0 (mm)"),
        ({"mu": 1.5}, "airr.fit.cramer_rao(): mu=1.5 must be a finite number > 0 and <= 1"),
        ({"mu": True}, "airr.fit.cramer_rao(): mu=True must be a finite number > 0 and <= 1"),
        ({"c_mm": torch.tensor(float("nan"))}, "airr.fit.cramer_rao(): c_mm=nan must be a finite number > 0 (mm)"),
        ({"a": 15.0}, "airr.fit.cramer_rao(): a=15.0 is not a valid guess; allowed: > 2 * k_lobes = 20"),
    ],
)
def test_bad_guess_is_one_line(tmp_path, kw, needle):
    imgs = {50.0: np.full((32, 32), 0.5)}
    _write_dataset(tmp_path / "ds", imgs, None)
    with pytest.raises(ValueError) as err:
        cramer_rao(tmp_path / "ds", **{**TRUTH, **kw})
    assert str(err.value).startswith(needle) and "\n" not in str(err.value)


def test_no_zero_degree_capture_is_one_line():
    cap = Capture(pathlib.Path("m.png"), "midair", 50.0, 10.0, 0.2, None, torch.zeros(32, 32))
    ds = Dataset(pathlib.Path("/tmp/x"), SCENE, (cap,))
    with pytest.raises(ValueError, match=r"^airr\.fit\.cramer_rao\(\): dataset '/tmp/x' has no midair capture at "
                       r"observation_angle_deg=0; the bound needs at least one \(it has angles \[10\.0\]\)"):
        cramer_rao(ds, **TRUTH)


def test_plan_bad_input():
    with pytest.raises(ValueError, match=r"^airr\.fit\.cramer_rao_plan\(\): distances_mm=\[\] is empty"):
        cramer_rao_plan(SCENE, [], **TRUTH)
    with pytest.raises(ValueError, match=r"^airr\.fit\.cramer_rao_plan\(\): distances_mm\[1\]=-5 must be a finite number > 0 \(mm\)$"):
        cramer_rao_plan(SCENE, [50.0, -5], **TRUTH)
    with pytest.raises(ValueError, match=r"^airr\.fit\.CaptureNoise\.from_camera\(\): exposure=0"):
        CaptureNoise.from_camera(NoiseConfig(), 1.0, exposure=0)


@pytest.mark.parametrize(
    ("kw", "message"),
    [
        ({"floor_variance": -1.0}, r"floor_variance=-1\.0 must be a finite number >= 0$"),
        ({"shot_variance_per_level": float("inf")}, r"shot_variance_per_level=inf must be a finite number >= 0$"),
        ({"shot_variance_per_level": True}, r"shot_variance_per_level=True must be a finite number >= 0$"),
        ({"spp": 0}, r"spp=0 must be None or an integer >= 1$"),
        ({"spp": 4.0}, r"spp=4\.0 must be None or an integer >= 1$"),
    ],
)
def test_capture_noise_refuses_bad_fields(kw, message):
    fields = {"shot_variance_per_level": 1e-4, "floor_variance": 1e-6, **kw}
    with pytest.raises(ValueError, match=r"^airr\.fit\.CaptureNoise\(\): " + message):
        CaptureNoise(**fields)
    assert CaptureNoise(1e-4, 0.0, spp=None).spp is None and CaptureNoise(0, 0.0, spp=8).spp == 8


@pytest.mark.slow
def test_bound_matches_the_spread_of_weighted_least_squares_fits():
    # 40 fits of (a, c, mu) on images exposed by airr-synth's camera at L = 50 and 250 mm
    # (32 px; the bound's relative sigma is ~0.6 % / 3 % / 0.06 %: the linear regime).
    # The sample std of 40 draws has a relative standard error of 1/sqrt(78) = 11 %; the
    # 0.65..1.4 window is about +-3 of them. A bound off by a factor (a wrong Jacobian,
    # noise model or weighting) falls outside.
    from tests.helpers import wls_fit_spread

    res = wls_fit_spread(SCENE, [50.0, 250.0], [1.0, 1.0], NoiseConfig(), TRUTH, n_fits=40, seed=1)
    assert res["refresh_shift"] < 0.05  # the chord solution is the WLS minimum
    for n in ("a", "c_mm", "mu"):
        ratio = res["std"][n] / res["bound"].sigma[n]
        assert 0.65 < ratio < 1.4, (n, ratio, res["std"][n], res["bound"].sigma[n])
    bias = res["estimates"].mean(axis=0) - np.array([TRUTH[n] for n in ("a", "c_mm", "mu")])
    for i, n in enumerate(("a", "c_mm", "mu")):
        assert abs(bias[i]) < 4 * res["bound"].sigma[n] / math.sqrt(40), (n, bias[i])


@pytest.mark.slow
def test_monte_carlo_variance_matches_the_renderer():
    # 24 renders at 16 spp with different seeds: their per-pixel sample variance against
    # (w^2 E[S^2] - I^2) / spp. Over the ~1000 pixels the sample variance (23 degrees of
    # freedom, independent pixels) averages to ~2 % relative standard error; measured 0.98
    # overall and 0.99 on the edge's pixels. The 10 % window is ~5 standard errors.
    import airr

    sc = _scene(50.0)
    imgs = np.stack([airr.render_midair(sc, 1400.0, 0.5, 0.85, spp=16, seed=100 + k).numpy() for k in range(24)])
    var = imgs.var(axis=0, ddof=1)
    m = capture_model(sc, **TRUTH, monte_carlo=True, oversample=OS)
    pred = m.mc_variance.numpy() / 16
    assert var.sum() / pred.sum() == pytest.approx(1.0, abs=0.1)
    edge = pred > 0.2 * pred.max()
    assert edge.sum() > 100
    assert var[edge].mean() / pred[edge].mean() == pytest.approx(1.0, abs=0.1)


def test_the_bound_runs_on_the_fits_torch_threads_and_gives_the_callers_back(monkeypatch):
    import airr.fit.information as info
    from airr.fit.core import FIT_TORCH_THREADS

    seen = []
    real = info.capture_model

    def spy(*args, **kwargs):
        seen.append(torch.get_num_threads())
        return real(*args, **kwargs)

    monkeypatch.setattr(info, "capture_model", spy)
    before = torch.get_num_threads()
    torch.set_num_threads(2)
    try:
        bound = cramer_rao_plan(SCENE, [50.0, 250.0], **TRUTH, oversample=OS)
        assert seen == [FIT_TORCH_THREADS, FIT_TORCH_THREADS] and torch.get_num_threads() == 2
        with pytest.raises(ValueError, match=r"^airr\.fit\.cramer_rao_plan\(\): distances_mm=\[\] is empty"):
            cramer_rao_plan(SCENE, [], **TRUTH)
        assert torch.get_num_threads() == 2  # restored after an error too
    finally:
        torch.set_num_threads(before)
    assert bound.sigma["c_mm"] > 0
