"""What a fit learns about its own renders as it runs, in one place: :class:`FitState`.

Everything else of the fit's problem is fixed once it is built (the scene, the grid, the
targets, the models); this is the part the stages change as the estimate moves, per point:

* the control variate's corrections and the reference curves' covariances
  (:func:`airr.fit.rendering.update_corrections`);
* the render variances and the whiteners of the likelihood (:func:`airr.fit.likelihood.update_weights`);
* the render's own edge geometry where the surrogate measures along it (:mod:`airr.fit.geometry`);
* the mu the MTF stages render at, from the captures' luminance (:func:`airr.fit.stages.estimate_render_mu`);
* the memo of detached renders (:func:`airr.fit.rendering.render`).

Each is written through one method here, by one module, and a stage's whole state goes to
its checkpoint record as JSON (:meth:`FitState.record`) and comes back from it
(:meth:`FitState.load`) so that a resumed fit continues from the same state.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Iterable

import numpy as np
import torch

from airr._cache import LRUCache
from airr.fit.points import Point, key, parse_point_text, point, point_text
from airr.mtf import EdgeGeometry

__all__ = ["RENDER_MEMO_SIZE", "FitState", "RenderGeometry", "StateRecord"]

#: Detached renders a fit keeps (:func:`airr.fit.rendering.render`): 64^2 float32 images are
#: 16 kB each, and the stages and the intervals ask for the same image several times (a
#: correction's fit-spp render is the render variance's first curve and the next round's
#: first residuals; a stage's last loss is the curvature's centre and the plots' curve).
RENDER_MEMO_SIZE = 256

#: ``{"corrections" | "render_var" | "reference_cov" | "render_geometry_at" | "render_mu": {"angle|distance": list}}``
StateRecord = dict[str, dict[str, list[Any]]]


def _detached_copy(t: torch.Tensor) -> torch.Tensor:
    return t.detach().clone()


@dataclass
class RenderGeometry:
    """The edge geometry of the fit's own render of a point, fitted at (a, c_mm) = :attr:`at`.

    Attributes:
        at: (a, c_mm) of the render(s) it was fitted on.
        geometry: the render's geometry (the scene's source), or None where the point has
            its own source images.
        geometries: one per :attr:`airr.fit.targets.Target.source_images` render, or None.
    """

    at: tuple[float, float]
    geometry: EdgeGeometry | None = None
    geometries: list[EdgeGeometry] | None = None


@dataclass
class FitState:
    """The fit's per-point state (module docstring). Keys are :data:`airr.fit.points.Point`."""

    #: ``(K + 1,)`` detached MTF(reference spp) - MTF(fit spp) at the last corrected estimate,
    #: added to the fit's rendered curves
    corrections: dict[Point, torch.Tensor] = field(default_factory=dict)
    #: ``(K + 1, K + 1)`` covariance of the control variate's reference curve (its render
    #: noise and the ghost's error)
    reference_cov: dict[Point, np.ndarray] = field(default_factory=dict)
    #: ``(K + 1,)`` Monte Carlo variance of the corrected rendered curve
    render_var: dict[Point, np.ndarray] = field(default_factory=dict)
    #: ``(K, K)`` whitener of the curve residual (:mod:`airr.fit.likelihood`)
    whiteners: dict[Point, torch.Tensor] = field(default_factory=dict)
    #: the render's own edge geometry, where the surrogate measures along it
    render_geometry: dict[Point, RenderGeometry] = field(default_factory=dict)
    #: mu the MTF stages render the point at, where it matters: the surface ghost added to the
    #: fit's images does not scale with mu, so the ghost's share of the image is the captures'
    #: only at their own mu (:func:`airr.fit.stages.estimate_render_mu`); elsewhere
    #: :attr:`airr.fit.fitproblem.FitProblem.mu_render`; one per observation angle (its key, deg)
    render_mu: dict[float, float] = field(default_factory=dict)
    #: camera blur variance (mm^2) held fixed at a point instead of profiled there
    #: (``fit.camera_blur``: the oblique angles, :func:`airr.fit.stages.fix_oblique_camera_blur`);
    #: made again from stage 1 in every run, so not in the checkpoint's record
    camera_blur_fixed: dict[Point, float] = field(default_factory=dict)
    #: detached renders by (point, float32 a, c_mm, mu, spp, seed, source image)
    renders: LRUCache[torch.Tensor] = field(
        default_factory=lambda: LRUCache(RENDER_MEMO_SIZE, copy=_detached_copy, register=False), repr=False
    )

    def set_correction(self, p: Point, delta: torch.Tensor) -> None:
        self.corrections[p] = delta

    def set_reference_cov(self, p: Point, cov: np.ndarray) -> None:
        self.reference_cov[p] = cov

    def set_weights(self, p: Point, render_var: np.ndarray | None, whitener: torch.Tensor) -> None:
        """The point's render variance (None: keep the one it has) and its whitener."""
        if render_var is not None:
            self.render_var[p] = render_var
        self.whiteners[p] = whitener

    def set_render_geometry(self, p: Point, geometry: RenderGeometry) -> None:
        self.render_geometry[p] = geometry

    def set_render_mu(self, angle: float, mu: float) -> None:
        self.render_mu[key(angle)] = float(mu)

    def record(self, points: Iterable[Point]) -> StateRecord:
        """The corrections, render variances, reference covariances, render-geometry points and
        render mus of ``points`` as JSON-ready lists (a stage's checkpoint record)."""
        out: StateRecord = {"corrections": {}, "render_var": {}, "render_geometry_at": {}, "reference_cov": {},
                            "render_mu": {}}
        for p in points:
            k = point(*p)
            rg = self.render_geometry.get(k)
            if rg is not None:
                out["render_geometry_at"][point_text(k)] = [float(rg.at[0]), float(rg.at[1])]
            if k in self.corrections:
                out["corrections"][point_text(k)] = self.corrections[k].tolist()
            if k in self.render_var:
                out["render_var"][point_text(k)] = np.asarray(self.render_var[k]).tolist()
            if k in self.reference_cov:
                out["reference_cov"][point_text(k)] = np.asarray(self.reference_cov[k]).tolist()
            if k[0] in self.render_mu:  # the angle's, under each of its points in the record
                out["render_mu"][point_text(k)] = [self.render_mu[k[0]]]
        return out

    def load(self, record: StateRecord | None) -> tuple[dict[Point, tuple[float, float]], list[Point]]:
        """Puts a :meth:`record`'s corrections, render variances, reference covariances and
        render mus back.

        Returns:
            The render-geometry points it names with their (a, c_mm) (the caller fits the
            geometry again where it was fitted elsewhere), and the points whose whiteners
            must be made again from the restored variances.
        """
        geometry_at: dict[Point, tuple[float, float]] = {}
        for name, values in (record or {}).items():
            for text, v in values.items():
                p = parse_point_text(text)
                if name == "corrections":
                    self.corrections[p] = torch.tensor(v, dtype=torch.float64)
                elif name == "render_geometry_at":
                    geometry_at[p] = (float(v[0]), float(v[1]))
                elif name == "reference_cov":
                    self.reference_cov[p] = np.asarray(v, dtype=np.float64)
                elif name == "render_mu":
                    self.render_mu[p[0]] = float(v[0])
                else:
                    self.render_var[p] = np.asarray(v, dtype=np.float64)
        weighted = [parse_point_text(text) for text in (record or {}).get("render_var", {})]
        return geometry_at, weighted
