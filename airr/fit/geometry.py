"""The edge geometry the surrogate measures the fit's renders along, matched to the captures.

The surrogate MTF of a render is taken along an edge geometry (its edge line, polarity and
sampling): the capture's where the capture shows the fit scene's edge (airr-synth's data),
else the render's own, fitted on a detached fit render (:func:`match_render_geometry`, at the
start; :func:`refresh_render_geometry`, at every correction). The render's geometry is the
fit's state (:attr:`airr.fit.state.FitState.render_geometry`); this module is its only writer.
"""
from __future__ import annotations

import warnings

import numpy as np
import torch

from airr.fit.fitproblem import FitProblem
from airr.fit.points import Point, point
from airr.fit.rendering import render, render_mu
from airr.fit.state import RenderGeometry
from airr.mtf import EdgeGeometry, slanted_edge_mtf

__all__ = ["match_render_geometry", "refresh_render_geometry"]


def match_render_geometry(problem: FitProblem, angle: float, dist: float, a: float, c_mm: float) -> None:
    """The surrogate measures the fit's renders along an edge geometry: the capture's where the
    capture shows the fit scene's edge (airr-synth's data), else the render's own.

    A real capture's edge (its angle, place and polarity in the crop) is not the fit scene's
    source edge; measuring a render along the capture's edge line would be wrong. The
    render's geometry is fitted on one render at the initial (a, c_mm) (detached), and again
    at the estimate with every correction (:func:`refresh_render_geometry`). It replaces the
    capture's when the point pools several captures or the two edge lines differ by more
    than half a pixel at either end of the crop. A single capture whose source view shows its
    edge line is kept as it is, without the render.
    """
    t = problem.target(angle, dist)
    if t.source_images is not None:  # each capture's own pattern: each render's own edge
        _fit_render_geometry(problem, angle, dist, a, c_mm)
        return
    if t.geometry is not None and t.n_captures == 1 and t.source is not None:
        # a capture with its source view (airr-synth's data): the same camera saw the fit
        # scene's edge if the source view's edge line is the capture's; no render needed
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            try:
                src = slanted_edge_mtf(t.source, problem.scene.pixel_pitch_mm,
                                       oversampling=problem.oversampling).geometry
            except ValueError:
                src = None
        if src is not None and _same_edge(t.geometry, src):
            return
    own = _render_geometry(problem, angle, dist, a, c_mm)
    if t.geometry is None or not _same_edge(t.geometry, own):
        problem.state.set_render_geometry(point(angle, dist), RenderGeometry((float(a), float(c_mm)), geometry=own))


def refresh_render_geometry(problem: FitProblem, points: list[Point], a: float, c_mm: float) -> None:
    """Fits the render's own edge geometry again at (a, c_mm), where a point uses one.

    The estimator's edge fit on a render depends a little on the render's blur, so a geometry
    fitted at the initial (a, c_mm) and kept measures the renders differently from how the
    captures, at the true blur, were measured, and biases a (docs/benchmarks.md, "Figures
    behind the fit's constants"). The stages call this with every control-variate
    correction, at the current estimate.
    """
    for angle, dist in points:
        if point(angle, dist) in problem.state.render_geometry:  # where match_render_geometry set one
            _fit_render_geometry(problem, angle, dist, a, c_mm)


def _fit_render_geometry(problem: FitProblem, angle: float, dist: float, a: float, c_mm: float) -> None:
    """The point's render geometry at (a, c_mm): each own pattern's render's, else the scene's."""
    t = problem.target(angle, dist)
    at = (float(a), float(c_mm))
    if t.source_images is not None:
        rg = RenderGeometry(at, geometries=[_render_geometry(problem, angle, dist, a, c_mm, src)
                                            for src in t.source_images])
    else:
        rg = RenderGeometry(at, geometry=_render_geometry(problem, angle, dist, a, c_mm))
    problem.state.set_render_geometry(point(angle, dist), rg)


def _render_geometry(
    problem: FitProblem, angle: float, dist: float, a: float, c_mm: float, source_image: str | None = None
) -> EdgeGeometry:
    """The exact estimator's edge geometry of one detached fit render at (a, c_mm)."""
    with torch.no_grad():
        img = render(problem, angle, dist, a, c_mm, render_mu(problem, angle), source_image=source_image)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return slanted_edge_mtf(img.detach().numpy().astype(np.float64), problem.scene.pixel_pitch_mm,
                                oversampling=problem.oversampling).geometry


def _same_edge(g1: EdgeGeometry, g2: EdgeGeometry) -> bool:
    if g1.shape != g2.shape or g1.transposed != g2.transposed or g1.polarity != g2.polarity:
        return False
    n = g1.shape[1] if g1.transposed else g1.shape[0]
    rows = np.array([0.0, n - 1.0])

    def line(g: EdgeGeometry) -> np.ndarray:
        t = (rows - g.row_center) / g.row_scale
        return sum(c * t**k for k, c in enumerate(g.coefficients))

    return bool(np.all(np.abs(line(g1) - line(g2)) <= 0.5))
