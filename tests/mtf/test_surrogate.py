"""Differentiable surrogate: agreement with the exact estimator, gradients, batching, module."""
from __future__ import annotations

import numpy as np
import pytest
import torch

from airr.mtf import SurrogateMTF, SurrogateMTFModule, slanted_edge_mtf, surrogate_mtf
from tests.mtf._helpers import assert_same_geometry, edge_image, edge_mtf_truth, max_error_to_nyquist


@pytest.mark.parametrize(
    "angle_deg, width_px, psf, orientation, noise",
    [
        (5.0, 1.0, "gaussian", "vertical", 0.0),
        (5.0, 0.6, "sinc2", "vertical", 0.003),     # the renders' heavy-tailed PSF
        (14.0, 2.0, "gaussian", "horizontal", 0.01),
        (-25.0, 0.8, "exponential", "vertical", 0.0),
    ],
)
def test_agrees_with_the_exact_estimator_within_0_01_up_to_nyquist(angle_deg, width_px, psf, orientation, noise):
    img = edge_image((128, 128), angle_deg, width_px=width_px, psf=psf, orientation=orientation,
                     noise_std=noise, rng=5)
    exact = slanted_edge_mtf(img, pixel_pitch=0.1)
    nyq = exact.frequencies <= 5.0 + 1e-9  # Nyquist = 0.5 cycle/px = 5 lp/mm
    for dtype in (torch.float32, torch.float64):
        sur = surrogate_mtf(torch.as_tensor(img, dtype=dtype), pixel_pitch=0.1)  # its own (detached) fit
        assert sur.mtf.dtype == dtype and sur.frequencies.dtype == dtype
        np.testing.assert_allclose(sur.frequencies.numpy(), exact.frequencies, rtol=1e-6)
        diff = np.abs(sur.mtf.numpy() - exact.mtf)[nyq]
        assert diff.max() < 0.01  # the contract
        # what it really is: rounding. The own fit is the exact's in torch; its coarse smoothing runs
        # in float32 and the centroid passes shrink that to ~1e-9 px: in float64 at most 6.9e-10 in
        # the MTF over the 630 edges of airr.bench.mtf_accuracy.
        assert diff.max() < (1e-4 if dtype == torch.float32 else 1e-8)


def test_known_answer_on_a_caller_supplied_grid():
    img = edge_image((128, 128), 5.0, width_px=1.5)
    f_lpmm = torch.linspace(0.0, 5.0, 26, dtype=torch.float64)
    sur = surrogate_mtf(torch.as_tensor(img), pixel_pitch=0.1, frequencies=f_lpmm)
    assert torch.equal(sur.frequencies, f_lpmm)
    truth = edge_mtf_truth(f_lpmm.numpy() * 0.1, 5.0, width_px=1.5)
    assert np.abs(sur.mtf.numpy() - truth).max() < 1e-3
    assert max_error_to_nyquist(f_lpmm.numpy() * 0.1, sur.mtf.numpy(), 5.0, 1.5) < 1e-3


def test_geometry_reuse_from_exact_result_and_from_previous_call():
    img = edge_image((96, 96), 6.0, width_px=1.2, noise_std=0.005, rng=1)
    exact = slanted_edge_mtf(img)
    x = torch.as_tensor(img)
    a = surrogate_mtf(x, geometry=exact)
    b = surrogate_mtf(x, geometry=a.geometry)
    c = surrogate_mtf(x, geometry=a)
    torch.testing.assert_close(a.mtf, b.mtf)
    torch.testing.assert_close(a.mtf, c.mtf)
    assert a.geometry == exact.geometry
    # a geometry is a fit of the first image: a blurrier image measured with it is blurrier
    blurred = torch.as_tensor(edge_image((96, 96), 6.0, width_px=2.0))
    assert float(surrogate_mtf(blurred, geometry=exact).mean_mtf(0.25)) < float(a.mean_mtf(0.25))


def test_gradcheck_float64_small_image():
    img = edge_image((20, 20), 8.0, width_px=1.0)
    geom = slanted_edge_mtf(img).geometry
    freqs = torch.tensor([0.05, 0.13, 0.31, 0.47], dtype=torch.float64)
    x = torch.as_tensor(img).clone().requires_grad_(True)
    assert torch.autograd.gradcheck(
        lambda t: surrogate_mtf(t, frequencies=freqs, geometry=geom).mtf, (x,), eps=1e-6, atol=1e-6
    )
    # and the mean MTF is differentiable too
    x.grad = None
    surrogate_mtf(x, geometry=geom).mean_mtf(0.4).backward()
    assert x.grad is not None and torch.isfinite(x.grad).all() and x.grad.abs().sum() > 0


def test_gradient_pushes_the_right_way():
    # Sharpening the edge raises the MTF: the gradient of mean MTF, applied as a step, must
    # increase it (first-order check on a 128 x 128 image, float32).
    img = edge_image((128, 128), 5.0, width_px=2.0)
    geom = slanted_edge_mtf(img).geometry
    x = torch.as_tensor(img, dtype=torch.float32).requires_grad_(True)
    m0 = surrogate_mtf(x, geometry=geom).mean_mtf(0.3)
    (g,) = torch.autograd.grad(m0, x)
    m1 = surrogate_mtf((x + 1e-3 * g / g.abs().max()).detach(), geometry=geom).mean_mtf(0.3)
    assert m1.item() > m0.detach().item()


def test_batched_equals_single_and_mixed_orientations():
    imgs = [
        edge_image((64, 64), 5.0, width_px=1.0),
        edge_image((64, 64), 9.0, width_px=2.0, orientation="horizontal", low=0.9, high=0.1),
        edge_image((64, 64), -13.0, width_px=0.7, psf="sinc2"),
    ]
    xb = torch.as_tensor(np.stack(imgs))
    freqs = torch.linspace(0, 0.5, 33, dtype=torch.float64)
    batch = surrogate_mtf(xb, frequencies=freqs)
    assert batch.mtf.shape == (3, 33)
    assert isinstance(batch.geometry, tuple) and len(batch.geometry) == 3
    for i, im in enumerate(imgs):
        single = surrogate_mtf(torch.as_tensor(im), frequencies=freqs)
        torch.testing.assert_close(batch.mtf[i], single.mtf, rtol=0, atol=1e-10)
        # the float32 coarse smoothing rounds differently in a batch: equal to ~1e-10 px, not bit for bit
        assert_same_geometry(single.geometry, batch.geometry[i], coef_px=1e-8)
    mm = batch.mean_mtf(0.5)
    assert mm.shape == (3,)
    # one shared geometry for the whole batch
    shared = surrogate_mtf(torch.as_tensor(np.stack([imgs[0]] * 4)), frequencies=freqs, geometry=batch.geometry[0])
    torch.testing.assert_close(shared.mtf[3], batch.mtf[0])


def test_module_and_function_agree():
    img = torch.as_tensor(edge_image((64, 64), 7.0, width_px=1.0), dtype=torch.float32)
    freqs = torch.linspace(0.0, 2.0, 11)
    geom = surrogate_mtf(img, pixel_pitch=0.25).geometry
    mod = SurrogateMTFModule(pixel_pitch=0.25, frequencies=freqs, geometry=geom)
    out = mod(img)
    assert isinstance(out, SurrogateMTF)
    torch.testing.assert_close(out.mtf, surrogate_mtf(img, 0.25, frequencies=freqs, geometry=geom).mtf)


@pytest.mark.skipif(not torch.cuda.is_available(), reason="needs a CUDA device")
def test_device_follows_the_input():
    img = torch.as_tensor(edge_image((64, 64), 7.0), device="cuda")
    out = surrogate_mtf(img)
    assert out.mtf.device == img.device and out.frequencies.device == img.device


@pytest.mark.parametrize(
    "image, kwargs, match",
    [
        (np.zeros((32, 32)), {}, r"surrogate_mtf\(\): image must be a torch.Tensor"),
        (torch.zeros(2, 2, 32, 32), {}, r"image must be \(H, W\) or batched \(B, H, W\); got shape \(2, 2, 32, 32\)"),
        (torch.zeros(32, 32, dtype=torch.int64), {}, r"image must be a floating tensor; got dtype torch.int64"),
        (torch.zeros(8, 32), {}, r"ROI of 8 x 32 px is too small"),
        (torch.full((32, 32), float("nan")), {}, r"surrogate_mtf\(\): image contains 1024 NaN and 0 Inf values"),
        (torch.full((32, 32), 0.5), {}, r"surrogate_mtf\(\): image is constant"),
        ("edge", {"pixel_pitch": 0.0}, r"pixel_pitch must be a positive finite number; got 0.0"),
        ("edge", {"frequencies": torch.tensor([0.1, 2.5])}, r"frequencies must lie in \[0, 2\)"),
        ("edge", {"frequencies": torch.tensor([-0.1])}, r"frequencies must lie in \[0, 2\)"),
        ("edge", {"geometry": "fit"}, r"geometry must be None, an EdgeGeometry.*got str"),
    ],
)
def test_bad_input_is_refused(image, kwargs, match):
    if isinstance(image, str):
        image = torch.as_tensor(edge_image((32, 32), 7.0))
    with pytest.raises(ValueError, match=match):
        surrogate_mtf(image, **kwargs)


def test_nan_is_refused_also_with_a_geometry():
    img = edge_image((32, 32), 7.0)
    geom = slanted_edge_mtf(img).geometry
    bad = torch.as_tensor(img).clone()
    bad[2, 3] = float("inf")
    with pytest.raises(ValueError, match=r"surrogate_mtf\(\): image contains 0 NaN and 1 Inf values"):
        surrogate_mtf(bad, geometry=geom)


def test_constant_image_with_a_geometry_is_refused():
    geom = slanted_edge_mtf(edge_image((32, 32), 7.0)).geometry
    with pytest.raises(ValueError, match=r"surrogate_mtf\(\): no edge step inside the geometry's window"):
        surrogate_mtf(torch.full((32, 32), 0.5, dtype=torch.float64), geometry=geom)


def test_geometry_of_another_shape_is_refused():
    geom = slanted_edge_mtf(edge_image((32, 32), 7.0)).geometry
    with pytest.raises(ValueError, match=r"geometry was fitted on a \(32, 32\) ROI, the image is \(40, 32\)"):
        surrogate_mtf(torch.as_tensor(edge_image((40, 32), 7.0)), geometry=geom)
    with pytest.raises(ValueError, match=r"got 2 geometries for a batch of 3"):
        surrogate_mtf(torch.as_tensor(np.stack([edge_image((32, 32), 7.0)] * 3)), geometry=[geom, geom])
