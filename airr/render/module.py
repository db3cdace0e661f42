"""``AIRRRenderer``: the renderer as a ``torch.nn.Module`` holding a, c_mm and mu."""
from __future__ import annotations

from typing import Sequence

import torch

from airr.render.api import render_midair
from airr.optics.parameters import RetroreflectorParameters
from airr.scene import SceneConfig


class AIRRRenderer(RetroreflectorParameters):
    """Holds the retroreflector parameters and renders mid-air images with them.

    The parametrisation is :class:`~airr.optics.parameters.RetroreflectorParameters`'s
    (log a, log c_mm, logit mu; plain values as the properties ``a``, ``c_mm``, ``mu``).
    ``forward`` is one call of :func:`airr.render_midair`.

    Args:
        a: initial diffraction lobe parameter (1/rad), > 0.
        c_mm: initial corner size (mm), > 0.
        mu: initial retroreflectance, 0 < mu < 1.
        scene: default scene for ``forward`` (default ``SceneConfig()``).
    """

    def __init__(
        self,
        a: float = 600.0,
        c_mm: float = 0.2,
        mu: float = 0.8,
        scene: SceneConfig | None = None,
    ) -> None:
        super().__init__(a, c_mm, mu, api="airr.AIRRRenderer()")
        self.scene = (scene or SceneConfig()).validate()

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
