"""MTF estimators: exact ISO 12233 slanted edge and a differentiable torch surrogate.

* :func:`slanted_edge_mtf` -> :class:`MTFResult`: the exact e-SFR (NumPy/OpenCV).
* :func:`surrogate_mtf` -> :class:`SurrogateMTF` (and :class:`SurrogateMTFModule`): the same
  estimator in torch, differentiable with respect to the pixels.
* :func:`read_image` (16-bit PNG/TIFF, 8-bit with linearisation) and :func:`find_edge_roi`
  for real photographs.
* :func:`find_chart_square` -> :class:`ChartSquare` and :func:`measure_chart_square` ->
  :class:`ChartMTF`: the chart's slanted square in a real photo, its four edges measured and
  combined (:mod:`airr.mtf.chart`); :mod:`airr.mtf.rectify` for oblique views.
* :func:`edge_image` / :func:`edge_mtf_truth`: analytic slanted edges (the tests' truth).
* :func:`mtf_on_grid` -> :class:`MTFOnGrid`: an image's MTF on a chosen frequency grid by
  either estimator (the one way callers measure an MTF).
* :func:`mean_mtf`: the mean MTF over 0 < f <= f_max (NumPy or torch); :func:`band_frequencies`
  and :func:`band_mask`: the band rule, written once.
* :func:`mtf_difference`: max or RMS |MTF - MTF_ref| over 0 <= f <= f_max, any two grids.
"""
from __future__ import annotations

from airr.mtf.band import band_frequencies, band_mask, mean_mtf
from airr.mtf.chart import ChartMTF, ChartSquare, EdgeMTF, SquareEdge, find_chart_square, measure_chart_square
from airr.mtf.compare import MTF_DIFFERENCE_METRICS, mtf_difference
from airr.mtf.geometry import EdgeGeometry, fit_edge_geometry
from airr.mtf.grid import MTF_METHODS, MTFOnGrid, mtf_on_grid
from airr.mtf.io import read_image
from airr.mtf.roi import EdgeROI, find_edge_roi
from airr.mtf.slanted_edge import MTFResult, slanted_edge_mtf
from airr.mtf.surrogate import SurrogateMTF, SurrogateMTFModule, surrogate_mtf
from airr.mtf.synthetic import edge_image, edge_mtf_crossing, edge_mtf_truth

__all__ = [
    "MTF_DIFFERENCE_METRICS",
    "MTF_METHODS",
    "MTFOnGrid",
    "ChartMTF",
    "ChartSquare",
    "EdgeMTF",
    "SquareEdge",
    "find_chart_square",
    "measure_chart_square",
    "EdgeGeometry",
    "EdgeROI",
    "MTFResult",
    "SurrogateMTF",
    "SurrogateMTFModule",
    "band_frequencies",
    "band_mask",
    "edge_image",
    "edge_mtf_crossing",
    "edge_mtf_truth",
    "find_edge_roi",
    "fit_edge_geometry",
    "mean_mtf",
    "mtf_difference",
    "mtf_on_grid",
    "read_image",
    "slanted_edge_mtf",
    "surrogate_mtf",
]
