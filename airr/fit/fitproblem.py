"""The :class:`FitProblem` type: what the stages, the likelihood and the renders work on.

Built once by :func:`airr.fit.problem.build_problem` (the fit's scene, the frequency grid,
one :class:`airr.fit.targets.Target` per point, the model of each point); after that only
its :attr:`FitProblem.state` changes (:class:`airr.fit.state.FitState`).
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np
import torch

from airr.fit.models import PointModel
from airr.fit.points import Point, key, point
from airr.fit.state import FitState
from airr.fit.targets import MeasureSettings, Target
from airr.model import ModelSetting
from airr.mtf import EdgeGeometry
from airr.scene import SceneConfig, edge_blur_mtf

__all__ = ["FitProblem", "blur_mtf"]


@dataclass
class FitProblem:
    """Everything the stages need: the fit's render scene, frequencies and measured targets."""

    scene: SceneConfig  #: the fit's render scene (0 degrees, shortest distance)
    frequencies: torch.Tensor  #: (K + 1,) float64 lp/mm, 0 .. f_max
    mtf_kind: str  #: 'surrogate' or 'exact'
    oversampling: int
    targets: dict[Point, Target]
    distances_mm: list[float]  #: at 0 degrees, increasing
    angles_deg: list[float]  #: 0 first
    mu_render: float = 0.8  #: mu of the MTF stages' renders until an angle has its own (FitState.render_mu)
    reference_spp: int = 0  #: spp of the control-variate reference renders (0: none)
    noise_realizations: int = 0  #: draws of the camera-noise bias estimate (0: no correction)
    noise_draws: int = 0  #: draws of the captures' MTF covariance (0: none; fit.noise_draws)
    #: Gaussian sigma (mm) the fit adds to the source edge (render.edge_blur_mm): the fit's
    #: renders show the edge blurred by it, the targets' curves carry its MTF
    #: (:func:`airr.scene.edge_blur_mtf`), so both are the same blurred scene's
    edge_blur_mm: float = 0.0
    #: every point's curve carries its own camera blur, profiled out of the likelihood
    #: (``fit.camera_blur``, :mod:`airr.fit.camera_blur`)
    camera_blur: bool = False
    #: the captures' own Monte Carlo variance over the reference render's, at every point:
    #: ``reference_spp / (capture spp x binning^2)`` for rendered captures whose manifest
    #: records their spp (airr-synth's), 0 for photos (``fit.capture_mc_noise``)
    capture_mc_ratio: float = 0.0
    #: point -> the model that images that capture (:mod:`airr.fit.models`); a capture
    #: without an entry is rendered with :attr:`scene` as it is.
    models: dict[Point, PointModel] = field(default_factory=dict)
    model_requested: str = "rendered"  #: the config's model.kind (rendered | analytic | auto)
    #: (display_size_mm, source_texture_resolution) of the captures' own scene, before the fit
    #: enlarges its display: the surface ghost is the captures' display seen in the sheet
    captured_display: tuple[float, int] | None = None
    #: sentences on how the captures were used (left-out captures, pooling); in the result's notes
    notes: list[str] = field(default_factory=list)
    #: the scene the fit assumes for the captures (:func:`airr.fit.assumptions.scene_assumptions`)
    assumptions: dict[str, Any] = field(default_factory=dict)
    #: what the stages change as they run (corrections, weights, render geometry, render memo)
    state: FitState = field(default_factory=FitState, repr=False)

    @property
    def shortest_mm(self) -> float:
        return self.distances_mm[0]

    @property
    def measurement(self) -> MeasureSettings:
        """How the captures (and so the renders) are measured."""
        return MeasureSettings(self.frequencies, self.mtf_kind, self.oversampling, self.noise_realizations,
                               self.noise_draws, self.edge_blur_mm)

    def shortest_at(self, angle: float) -> float:
        """The shortest floating distance with captures at ``angle`` (mm): where stages 2 and
        3 fit it (:meth:`airr.fit.data.FitData.shortest_at`)."""
        ds = [d for (t, d) in self.targets if t == key(angle)]
        return min(ds) if ds else self.shortest_mm

    def target(self, angle: float, distance: float) -> Target:
        return self.targets[point(angle, distance)]

    def scene_for(self, angle: float, distance: float) -> SceneConfig:
        return self.scene.replace(observation_angle_deg=float(angle), floating_distance_mm=float(distance))

    def setting_for(self, angle: float, distance: float) -> ModelSetting | None:
        """The :class:`airr.model.ModelSetting` of the capture at (angle, distance), or None."""
        pm = self.models.get(point(angle, distance))
        return None if pm is None else pm.setting

    def edge_geometries(self, angle: float, distance: float) -> list[EdgeGeometry | None]:
        """The edge geometries the surrogate measures the point's renders along: one per
        :attr:`Target.source_images` render, else one (the render's own where the point has
        one, :attr:`FitState.render_geometry`, else the capture's)."""
        t = self.target(angle, distance)
        rg = self.state.render_geometry.get(point(angle, distance))
        if t.source_images is None:
            return [rg.geometry if rg is not None and rg.geometry is not None else t.geometry]
        own = rg.geometries if rg is not None else None
        return list(own) if own else [None] * len(t.source_images)

    def measured_means(self) -> torch.Tensor:
        return torch.tensor([self.target(0.0, d).mean_mtf for d in self.distances_mm], dtype=torch.float64)


def blur_mtf(problem: FitProblem, angle: float) -> np.ndarray:
    """``(K + 1,)`` MTF of the fit's source blur at ``angle`` (ones without blur)."""
    return edge_blur_mtf(problem.frequencies.numpy(), problem.edge_blur_mm, angle)
