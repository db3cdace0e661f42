"""The camera blur nuisance (fit.camera_blur): the profiled blur, and a fit whose captures were
blurred by known, different amounts per distance."""
from __future__ import annotations

import math

import cv2
import numpy as np
import pytest
import torch
import yaml

from airr.fit.camera_blur import blurred, profile_blur

F = torch.linspace(0.03, 0.6, 20, dtype=torch.float64)
NOISE = 0.005


def _curve_and_capture(sigma_mm: float, seed: int = 0) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
    y = torch.exp(-F / 0.8)
    rng = np.random.default_rng(seed)
    t = blurred(y, F, sigma_mm**2) + torch.from_numpy(rng.normal(0.0, NOISE, F.numel()))
    return y, t, torch.eye(F.numel(), dtype=torch.float64) / NOISE


def test_profiled_blur_recovers_a_known_blur_within_its_error():
    z = []
    for seed in range(20):
        y, t, w = _curve_and_capture(0.25, seed)
        _, est = profile_blur(w, y, t, F)
        assert not est.at_bound
        z.append((est.s_mm2 - 0.25**2) / est.s_stderr_mm2)
    z = np.asarray(z)
    assert abs(z.mean()) < 3.0 / math.sqrt(z.size) and 0.6 < z.std() < 1.5, z


def test_profiled_blur_carries_its_implicit_derivative():
    y, t, w = _curve_and_capture(0.25)
    yy = y.clone().requires_grad_(True)
    s, _ = profile_blur(w, yy, t, F)
    (grad,) = torch.autograd.grad(s, yy)
    for i in (0, 7, 15):
        eps = 1e-6
        yp = y.clone()
        yp[i] += eps
        s_p, _ = profile_blur(w, yp, t, F)
        fd = (float(s_p) - float(s.detach())) / eps
        assert grad[i] == pytest.approx(fd, rel=0.1, abs=1e-6)
    assert float(grad.abs().max()) > 1e-4  # a derivative that is there, not zeros


def test_a_curve_sharper_than_the_model_keeps_no_blur():
    y, t, w = _curve_and_capture(0.0)
    _, est = profile_blur(w, y * torch.exp(-F), t, F)  # the model is blurrier than the capture
    assert est.at_bound and est.s_mm2 == 0.0 and est.sigma_interval_mm(1.645)[0] == 0.0


def test_camera_blur_needs_the_likelihood():
    from airr.data import load_dataset
    from airr.fit import FitDataError, fit

    with pytest.raises(FitDataError, match="fit.camera_blur=true needs loss=likelihood"):
        fit(load_dataset("data/synthetic"), {"fit": {"camera_blur": True, "loss": "paper"}, "progress": False})


#: known camera blurs per floating distance (mm at the image plane): none, mild, strong
BLURS = {150.0: 0.0, 300.0: 0.12, 450.0: 0.25}


def _blurred_mmap_dataset(root, seed: int = 3):
    """A small MMAP dataset whose captures are blurred by BLURS, with camera noise added after."""
    from airr.data.synth import AngleTruth, GroundTruth, synthesize
    from airr.scene import SceneConfig

    truth = GroundTruth(c_mm=0.3, angles=(AngleTruth(observation_angle_deg=0.0, a=1500.0, mu=0.8),))
    scene = SceneConfig(device="mmap", image_size_mm=6.4, resolution=64, edge_angle_deg=5.0, dark_level=0.1,
                        surface_reflection=False)
    synthesize(truth, scene, list(BLURS), [0.0], root, spp=256, texture_resolution=1024, seed=seed,
               noise={"shot_noise": False, "read_noise_e": 0.0})
    manifest = yaml.safe_load((root / "manifest.yaml").read_text())
    rng = np.random.default_rng(seed)
    for entry in manifest["images"]:
        path = root / entry["file"]
        codes = cv2.imread(str(path), cv2.IMREAD_UNCHANGED).astype(np.float64) - entry["black_level"]
        if entry["kind"] == "midair":
            sigma_px = BLURS[float(entry["floating_distance_mm"])] / float(entry["pixel_pitch_mm"])
            if sigma_px > 0:
                codes = cv2.GaussianBlur(codes, (0, 0), sigma_px, borderType=cv2.BORDER_REPLICATE)
        codes = codes + rng.normal(0.0, 0.004 * codes.max(), codes.shape)
        cv2.imwrite(str(path), np.clip(np.rint(codes + entry["black_level"]), 0, 65535).astype(np.uint16))
    return truth


@pytest.mark.slow  # a three-stage fit (~20 s); the quick path keeps the profiled blur's own checks above
def test_a_fit_with_camera_blur_recovers_each_capture_blur_and_the_shared_a(tmp_path):
    from airr.data import load_dataset
    from airr.fit import fit

    _blurred_mmap_dataset(tmp_path / "ds")
    data = load_dataset(tmp_path / "ds")
    # the captures' source texel (1024 over the display) is the fit's too: it blurs the edge
    cfg = {"model": {"kind": "analytic"}, "fit": {"crb": False, "profile": False}, "progress": False,
           "retroreflector": {"a": 1400.0, "c_mm": 0.35}, "scene": {"source_texture_resolution": 1024}}
    plain = fit(data, cfg)
    res = fit(data, {**cfg, "fit": {**cfg["fit"], "camera_blur": True}})
    s1 = res.uncertainty["stage1"]
    # the blurs differ per distance: without the nuisance no shared a, c_mm fits the curves
    assert plain.uncertainty["stage1"]["chi2"] / plain.uncertainty["stage1"]["dof"] > 3.0
    assert s1["chi2"] / s1["dof"] < 1.6, s1["chi2"] / s1["dof"]
    blur = res.uncertainty["camera_blur"]
    for d, sigma in BLURS.items():
        got = blur[f"0 deg, {d:g} mm"]
        lo, hi = got["sigma_interval_mm"]
        # the capture's blur, found beside the device's own (the pixel grid's discrete kernel
        # that blurred it differs from a Gaussian by a few um)
        assert lo - 0.005 <= sigma <= hi + 0.005, (d, got)
    e = res.angles[0]
    assert abs(e.a / 1500.0 - 1.0) < 0.03 and abs(res.c_mm / 0.3 - 1.0) < 0.06, (e.a, res.c_mm)
    assert res.c_mm_interval[0] <= 0.3 <= res.c_mm_interval[1], res.c_mm_interval
    # and the plain fit misses them: the blurs went into a and c_mm
    assert abs(plain.angles[0].a / 1500.0 - 1.0) > 0.1
