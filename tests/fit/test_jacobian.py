"""The stages' Jacobian by forward-mode autograd (``optim.gradient=jvp``), end to end.

Residuals as in Eq. 6: the surrogate MTF of a render minus a fixed target curve, over
(log a, log c_mm). The forward-mode columns must match common-random-number central
differences, and J^T r must equal the reverse-mode gradient of |r|^2 / 2 through the same
render (one graph, two directions: they agree to float32 rounding).
"""
from __future__ import annotations

import math

import numpy as np
import pytest
import torch

from airr.fit.losses import frequency_grid
from airr.fit.optimiser import forward_jacobian
from airr.mtf import slanted_edge_mtf, surrogate_mtf
from airr.render import SceneConfig, render_midair

pytestmark = pytest.mark.slow

SCENE = SceneConfig(image_size_mm=6.4, resolution=32, spp=256, floating_distance_mm=100.0)
PITCH = SCENE.image_size_mm / SCENE.resolution
FREQS = frequency_grid(1.0, 10)


def _residual_fn():
    target_img = render_midair(SCENE, 900.0, 0.35, 0.8, seed=7).double()
    geometry = slanted_edge_mtf(target_img.numpy(), PITCH).geometry
    target = surrogate_mtf(target_img, PITCH, frequencies=FREQS, geometry=geometry).mtf.detach()

    def residuals(x: torch.Tensor) -> torch.Tensor:
        img = render_midair(SCENE, x[0].exp().float(), x[1].exp().float(), 0.8, seed=3)
        return surrogate_mtf(img.double(), PITCH, frequencies=FREQS, geometry=geometry).mtf[1:] - target[1:]

    return residuals


def test_forward_jacobian_matches_differences_and_reverse_mode():
    residuals = _residual_fn()
    x = np.array([math.log(800.0), math.log(0.3)])
    jac = forward_jacobian(residuals, x)
    assert jac.shape == (FREQS.numel() - 1, 2)
    h = 0.005
    for i in range(2):
        e = np.zeros(2)
        e[i] = h
        with torch.no_grad():
            fd = (residuals(torch.from_numpy(x + e)) - residuals(torch.from_numpy(x - e))) / (2 * h)
        col = jac[:, i]
        assert float(col.norm()) > 1e-3, (i, col)
        assert float((col - fd).norm() / fd.norm()) < 0.1, (i, col, fd)
    t = torch.from_numpy(x).requires_grad_(True)
    r = residuals(t)
    (g,) = torch.autograd.grad(0.5 * (r * r).sum(), t)
    jtr = jac.T @ r.detach().double()
    assert torch.allclose(g, jtr, rtol=1e-3, atol=1e-8), (g, jtr)
