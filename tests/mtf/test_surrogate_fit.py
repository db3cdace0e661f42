"""The surrogate's own torch edge fit: the exact fit's geometry, no NumPy, batches, gradients, bad input."""
from __future__ import annotations

import numpy as np
import pytest
import torch

import airr.mtf.geometry as exact_geometry
import airr.mtf.surrogate as surrogate_module
from airr.mtf import SurrogateMTFModule, slanted_edge_mtf, surrogate_mtf
from tests.mtf._helpers import assert_same_geometry, edge_image, edge_mtf_truth


@pytest.mark.parametrize(
    "shape, angle_deg, kwargs, fit",
    [
        ((128, 128), 5.0, dict(width_px=1.0), {}),
        ((128, 128), 12.0, dict(width_px=2.0, low=0.9, high=0.1), {}),               # bright to dark
        ((96, 128), -8.0, dict(width_px=4.0, orientation="horizontal", noise_std=0.01, rng=3), {}),
        ((128, 96), 22.0, dict(width_px=0.6, psf="sinc2", noise_std=0.003, rng=4), {}),
        ((64, 64), 6.0, dict(width_px=1.5), dict(fit_order=2)),
        ((64, 64), 9.0, dict(width_px=1.0, noise_std=0.005, rng=6), dict(window="hann")),
        ((64, 64), 9.0, dict(width_px=1.0), dict(window="none", oversampling=8)),
    ],
)
def test_own_fit_reproduces_the_exact_estimator(shape, angle_deg, kwargs, fit):
    img = edge_image(shape, angle_deg, **kwargs)
    exact = slanted_edge_mtf(img, pixel_pitch=0.1, **fit)
    sur = surrogate_mtf(torch.as_tensor(img), pixel_pitch=0.1, **fit)
    # the edge to ~1e-9 px (float32 coarse smoothing, contracted by two centroid passes)
    assert_same_geometry(sur.geometry, exact.geometry, coef_px=1e-7)
    np.testing.assert_allclose(sur.frequencies.numpy(), exact.frequencies, rtol=1e-12)
    assert np.abs(sur.mtf.numpy() - exact.mtf).max() < 1e-8  # measured: at most 6.9e-10 over 630 edges


def test_own_fit_never_leaves_torch(monkeypatch):
    img = torch.as_tensor(np.stack([edge_image((64, 64), a, width_px=1.2) for a in (5.0, -9.0)]))

    def refuse(*args, **kwargs):
        raise AssertionError("the own fit must not call the NumPy estimator or read the pixels to NumPy")

    for name in ("fit_edge_geometry", "bin_plan", "esf_from_plan", "lsf_window"):
        monkeypatch.setattr(exact_geometry, name, refuse)
    monkeypatch.setattr(surrogate_module, "bin_plan", refuse)
    monkeypatch.setattr(surrogate_module, "lsf_window", refuse)
    monkeypatch.setattr(torch.Tensor, "numpy", refuse)
    x = img.clone().requires_grad_(True)
    out = surrogate_mtf(x, frequencies=torch.linspace(0.0, 0.5, 11, dtype=torch.float64))
    out.mean_mtf(0.5).sum().backward()
    assert out.mtf.shape == (2, 11) and torch.isfinite(x.grad).all()
    monkeypatch.undo()
    ref = slanted_edge_mtf(img[1].numpy(), window="auto")
    assert_same_geometry(out.geometry[1], ref.geometry, coef_px=1e-7)  # read lazily, after the call


def test_known_answer_gaussian_edges_in_one_batch():
    # Gaussian-blurred straight edges integrated over square pixels: MTF = exp(-2 pi^2 s^2 f^2) sinc sinc
    cases = [(3.5, 0.5), (8.0, 1.0), (16.0, 2.0), (28.0, 3.0)]
    imgs = np.stack([edge_image((128, 128), a, width_px=s) for a, s in cases])
    f_px = np.linspace(0.0, 0.5, 65)
    out = surrogate_mtf(torch.as_tensor(imgs), frequencies=torch.as_tensor(f_px))
    for i, (a, s) in enumerate(cases):
        err = np.abs(out.mtf[i].numpy() - edge_mtf_truth(f_px, a, width_px=s)).max()
        assert err < 5e-3, (a, s, err)  # the exact's worst noise-free edge of the accuracy set: 3.4e-3


@pytest.mark.slow
def test_mixed_orientations_on_a_non_square_roi_equal_single_fits():
    imgs = [
        edge_image((48, 80), 7.0, width_px=1.0),
        edge_image((48, 80), -11.0, width_px=1.5, orientation="horizontal"),
        edge_image((48, 80), 15.0, width_px=0.8, low=0.8, high=0.2),
    ]
    freqs = torch.linspace(0.0, 0.5, 21, dtype=torch.float64)
    batch = surrogate_mtf(torch.as_tensor(np.stack(imgs)), frequencies=freqs)
    assert [g.transposed for g in batch.geometry] == [False, True, False]
    for i, im in enumerate(imgs):
        single = surrogate_mtf(torch.as_tensor(im), frequencies=freqs)
        torch.testing.assert_close(batch.mtf[i], single.mtf, rtol=0, atol=1e-10)
        exact = slanted_edge_mtf(im)
        assert_same_geometry(batch.geometry[i], exact.geometry, coef_px=1e-7)


def test_gradcheck_float64_at_the_own_fit():
    # The geometry is detached: the gradient is the MTF's at the fitted geometry held fixed.
    img = torch.as_tensor(edge_image((20, 20), 8.0, width_px=1.0, noise_std=0.002, rng=1))
    freqs = torch.tensor([0.05, 0.13, 0.31, 0.47], dtype=torch.float64)
    x = img.clone().requires_grad_(True)
    own = surrogate_mtf(x, frequencies=freqs)
    assert torch.autograd.gradcheck(
        lambda t: surrogate_mtf(t, frequencies=freqs, geometry=own).mtf, (x,), eps=1e-6, atol=1e-6
    )
    (g_own,) = torch.autograd.grad(own.mean_mtf(0.4), x)
    (g_fixed,) = torch.autograd.grad(surrogate_mtf(x, frequencies=freqs, geometry=own.geometry).mean_mtf(0.4), x)
    torch.testing.assert_close(g_own, g_fixed, rtol=1e-9, atol=1e-12)


def test_the_detached_geometry_misses_little_of_the_full_derivative_on_a_64px_roi():
    # Central differences of the whole estimator (refitting every time) along a random direction,
    # against the detached gradient. Measured: 3e-4 of it at 64 px (1.7e-3 at 32 px; on a 20 px
    # ROI the refit edge tilt carries about half of it).
    img = torch.as_tensor(edge_image((64, 64), 12.0, width_px=2.0, noise_std=0.002, rng=1))
    freqs = torch.tensor([0.05, 0.13, 0.31, 0.47], dtype=torch.float64)
    x = img.clone().requires_grad_(True)
    (g,) = torch.autograd.grad(surrogate_mtf(x, frequencies=freqs).mean_mtf(0.47), x)
    v = torch.randn(img.shape, generator=torch.Generator().manual_seed(0), dtype=torch.float64)
    eps = 1e-6
    full = (surrogate_mtf(img + eps * v, frequencies=freqs).mean_mtf(0.47)
            - surrogate_mtf(img - eps * v, frequencies=freqs).mean_mtf(0.47)) / (2 * eps)
    assert abs(float((g * v).sum()) - float(full)) < 1e-2 * abs(float(full))


def test_reusing_a_result_reuses_its_plan(monkeypatch):
    img = torch.as_tensor(edge_image((64, 64), 7.0, width_px=1.0, noise_std=0.003, rng=2))
    freqs = torch.linspace(0.0, 1.0, 17, dtype=torch.float64)
    first = surrogate_mtf(img, frequencies=freqs)

    def refuse(*args, **kwargs):
        raise AssertionError("a supplied SurrogateMTF must not be refitted")

    monkeypatch.setattr(surrogate_module, "fit_edge_plan", refuse)
    monkeypatch.setattr(surrogate_module, "bin_plan", refuse)
    again = surrogate_mtf(img * 2.0 + 0.1, frequencies=freqs, geometry=first)  # the MTF ignores gain and offset
    torch.testing.assert_close(again.mtf, first.mtf)
    three = surrogate_mtf(torch.stack([img] * 3), frequencies=freqs, geometry=first)  # one plan for a batch
    assert three.mtf.shape == (3, 17) and len(three.geometry) == 3
    torch.testing.assert_close(three.mtf[2], first.mtf)
    module = SurrogateMTFModule(frequencies=freqs, geometry=first)
    torch.testing.assert_close(module(img).mtf, first.mtf)


def test_module_and_function_agree_with_the_own_fit():
    img = torch.as_tensor(edge_image((64, 64), 7.0, width_px=1.0), dtype=torch.float32)
    freqs = torch.linspace(0.0, 2.0, 11)
    out = SurrogateMTFModule(pixel_pitch=0.25, frequencies=freqs)(img)
    torch.testing.assert_close(out.mtf, surrogate_mtf(img, 0.25, frequencies=freqs).mtf)


def test_cpu_device_and_dtype_follow_the_input():
    img = torch.as_tensor(edge_image((48, 48), 7.0, width_px=1.0), dtype=torch.float32, device="cpu")
    out = surrogate_mtf(img, 0.1)
    assert out.mtf.device == img.device and out.frequencies.device == img.device
    assert out.mtf.dtype == torch.float32 and out.frequencies.dtype == torch.float32
    assert out._plan.index.device == img.device


@pytest.mark.skipif(not torch.cuda.is_available(), reason="needs a CUDA device")
def test_own_fit_on_cuda_matches_cpu():
    img = torch.as_tensor(np.stack([edge_image((64, 64), a, width_px=1.0) for a in (5.0, 12.0)]))
    cpu = surrogate_mtf(img)
    gpu = surrogate_mtf(img.cuda())
    assert gpu.mtf.device.type == "cuda"
    torch.testing.assert_close(gpu.mtf.cpu(), cpu.mtf, rtol=0, atol=1e-9)


@pytest.mark.parametrize(
    "kwargs, match",
    [
        (dict(fit_order=0), r"surrogate_mtf\(\): fit_order=0 must be an integer from 1 to 5$"),
        (dict(fit_order=1.5), r"surrogate_mtf\(\): fit_order=1\.5 must be an integer from 1 to 5$"),
        (dict(window="kaiser"), r"surrogate_mtf\(\): unknown window 'kaiser'; allowed: auto, none, hann"),
        (dict(oversampling=0), r"surrogate_mtf\(\): oversampling must be an integer from 1 to 16; got 0"),
    ],
)
def test_bad_fit_settings_are_refused(kwargs, match):
    with pytest.raises(ValueError, match=match):
        surrogate_mtf(torch.as_tensor(edge_image((32, 32), 7.0)), **kwargs)


def test_a_constant_item_in_a_batch_is_named():
    batch = torch.stack([torch.as_tensor(edge_image((32, 32), 7.0)), torch.full((32, 32), 0.5, dtype=torch.float64)])
    with pytest.raises(ValueError, match=r"surrogate_mtf\(\): image 1 of the batch is constant \(every pixel = 0.5\)"):
        surrogate_mtf(batch)


def test_coarse_smoothing_matrices_equal_opencv_blur_and_central_difference():
    # the exact fit's coarse edge: cv2.GaussianBlur (13 taps, sigma 1.5, replicate border), then
    # (s[j + 1] - s[j - 1]) / 2; the torch fit folds both into two banded float32 matrices
    import cv2

    from airr.mtf._torch_geometry import _smooth_row_derivative

    rng = np.random.default_rng(7)
    img = rng.uniform(0.0, 1.0, size=(2, 23, 31))
    sign = torch.tensor([1.0, -1.0], dtype=torch.float64)
    got = _smooth_row_derivative(torch.as_tensor(img), sign).double().numpy()
    for i, s in enumerate((1.0, -1.0)):
        blur = cv2.GaussianBlur(img[i], (13, 13), 1.5, borderType=cv2.BORDER_REPLICATE)
        want = s * 0.5 * (blur[:, 2:] - blur[:, :-2])
        assert got[i].shape == want.shape
        assert np.abs(got[i] - want).max() < 1e-6  # float32 products of values <= 1 (measured 2e-8)


def test_reused_buffers_do_not_leak_into_earlier_results():
    # the fit keeps a few large temporaries between calls; no returned tensor may alias them
    a = torch.as_tensor(np.stack([edge_image((48, 48), 7.0, width_px=1.0), edge_image((48, 48), -11.0, width_px=2.0)]))
    b = torch.as_tensor(np.stack([edge_image((48, 48), 19.0, width_px=3.0, orientation="horizontal"),
                                  edge_image((48, 48), 4.0, width_px=0.7)]))
    first = surrogate_mtf(a)
    plan = {k: v.clone() for k, v in vars(first._plan).items() if isinstance(v, torch.Tensor)}
    mtf = first.mtf.detach().clone()
    surrogate_mtf(b)  # same shapes: the same buffers
    for k, v in plan.items():
        assert torch.equal(getattr(first._plan, k), v), k
    again = surrogate_mtf(a)
    assert torch.equal(again.mtf.detach(), mtf)
    assert first.geometry == again.geometry


def test_the_fit_runs_in_and_out_of_inference_mode_in_either_order():
    # the reused buffers must be normal tensors whichever mode created them
    a = torch.as_tensor(np.stack([edge_image((40, 40), 8.0, width_px=1.0)] * 2))
    with torch.inference_mode():
        first = surrogate_mtf(a).mtf.clone()
    x = a.clone().requires_grad_(True)
    out = surrogate_mtf(x)
    out.mtf.sum().backward()
    assert torch.equal(out.mtf.detach(), first) and torch.isfinite(x.grad).all()
    with torch.inference_mode():
        assert torch.equal(surrogate_mtf(a).mtf, first)
