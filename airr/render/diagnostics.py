"""Diagnostics of the renderer's gradients (where attached gradients are wrong)."""
from __future__ import annotations

import warnings
from dataclasses import dataclass

import torch

from airr.render.api import render_midair
from airr.scene import DisplayEdgeWarning, SceneConfig, display_margin_mm, lobe_reach_mm


@dataclass(frozen=True)
class GradientCheck:
    """Attached against finite-difference gradient of one loss with respect to ``a``."""

    a: float
    reach_mm: float  #: the lobe's reach on the source (``lobe_reach_mm``)
    margin_mm: float  #: view-to-display-edge distance (``display_margin_mm``)
    attached: float  #: d loss / d a from the reparameterised render
    finite_difference: float  #: central difference, same seed, step 1% of a
    bias: float  #: |attached - finite_difference| / |finite_difference|

    @property
    def warned(self) -> bool:
        """Whether render_midair warns (DisplayEdgeWarning) for this scene and a."""
        return self.reach_mm > self.margin_mm


def display_edge_gradient_check(
    scene: SceneConfig, a: float, c_mm: float = 0.3, mu: float = 0.8, *, seed: int = 0
) -> GradientCheck:
    """Measures the bias of d loss / d a that the display edge causes.

    The loss is the MSE to a reference render (a * 0.7, c_mm 0.6, mu 0.6, another seed); the
    reference is the same for both derivatives, which share the seed (common random numbers).
    With the lobe inside the display the two agree to Monte Carlo precision; when the lobe
    reaches past the display edge, the attached gradient misses the boundary term.
    """
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DisplayEdgeWarning)
        ref = render_midair(scene, 0.7 * a, 0.6, 0.6, seed=seed + 7).detach()

        def loss(img: torch.Tensor) -> torch.Tensor:
            return ((img - ref) ** 2).mean()

        x = torch.tensor(float(a), requires_grad=True)
        loss(render_midair(scene, x, c_mm, mu, seed=seed)).backward()
        h = 0.01 * a
        fd = (
            float(loss(render_midair(scene, a + h, c_mm, mu, seed=seed)))
            - float(loss(render_midair(scene, a - h, c_mm, mu, seed=seed)))
        ) / (2.0 * h)
    ad = float(x.grad)
    return GradientCheck(
        a=float(a),
        reach_mm=lobe_reach_mm(scene, a, c_mm),
        margin_mm=display_margin_mm(scene),
        attached=ad,
        finite_difference=fd,
        bias=abs(ad - fd) / max(abs(fd), 1e-30),
    )
