"""``AIRRRenderer``: the renderer as a ``torch.nn.Module`` holding a, c_mm and mu."""
from __future__ import annotations

import math
from typing import Sequence

import torch
from torch import nn

from airr.render.api import render_midair
from airr.render.scene import SceneConfig


def _logit(p: float) -> float:
    p = min(max(p, 1e-6), 1.0 - 1e-6)
    return math.log(p / (1.0 - p))


class AIRRRenderer(nn.Module):
    """Holds the retroreflector parameters and renders mid-air images with them.

    Positivity is kept by the parametrisation: a = exp(log_a), c_mm = exp(log_c_mm),
    mu = sigmoid(logit_mu). The plain values are the properties ``a``, ``c_mm``, ``mu``
    (tensors in the graph). ``forward`` is one call of :func:`airr.render_midair`.

    Args:
        a: initial diffraction lobe parameter (1/rad), > 0.
        c_mm: initial corner size (mm), > 0.
        mu: initial retroreflectance, in (0, 1) (clamped to 1e-6 from the ends).
        scene: default scene for ``forward`` (default ``SceneConfig()``).
    """

    def __init__(
        self,
        a: float = 600.0,
        c_mm: float = 0.2,
        mu: float = 0.8,
        scene: SceneConfig | None = None,
    ) -> None:
        super().__init__()
        for name, value in (("a", a), ("c_mm", c_mm)):
            if not (math.isfinite(value) and value > 0):
                raise ValueError(f"AIRRRenderer: {name}={value!r} must be finite and > 0.")
        if not (math.isfinite(mu) and 0.0 <= mu <= 1.0):
            raise ValueError(f"AIRRRenderer: mu={mu!r} out of range; allowed: [0, 1].")
        self.log_a = nn.Parameter(torch.tensor(math.log(a)))
        self.log_c_mm = nn.Parameter(torch.tensor(math.log(c_mm)))
        self.logit_mu = nn.Parameter(torch.tensor(_logit(mu)))
        self.scene = (scene or SceneConfig()).validate()

    @property
    def a(self) -> torch.Tensor:
        return self.log_a.exp()

    @property
    def c_mm(self) -> torch.Tensor:
        return self.log_c_mm.exp()

    @property
    def mu(self) -> torch.Tensor:
        return torch.sigmoid(self.logit_mu)

    def forward(
        self,
        scene: SceneConfig | None = None,
        *,
        source: torch.Tensor | None = None,
        spp: int | None = None,
        seed: int | None = None,
    ) -> torch.Tensor:
        """(resolution, resolution) mid-air image of ``scene`` (default: the module's)."""
        return render_midair(
            scene or self.scene, self.a, self.c_mm, self.mu, spp=spp, seed=seed, source=source
        )

    def render_batch(
        self,
        scenes: Sequence[SceneConfig],
        *,
        spp: int | None = None,
        seed: int | None = None,
    ) -> torch.Tensor:
        """Renders several scenes (floating distances, angles) with the same parameters.

        Returns:
            (B, resolution, resolution) tensor; all scenes must share ``resolution``.
        """
        if not scenes:
            raise ValueError("AIRRRenderer.render_batch(): scenes is empty.")
        sizes = {s.resolution for s in scenes}
        if len(sizes) != 1:
            raise ValueError(
                f"AIRRRenderer.render_batch(): scenes have different resolutions {sorted(sizes)}."
            )
        return torch.stack([self.forward(s, spp=spp, seed=seed) for s in scenes])

    def extra_repr(self) -> str:
        return f"a={float(self.a):.4g}, c_mm={float(self.c_mm):.4g}, mu={float(self.mu):.4g}"
