"""Helpers of the MTF tests: analytic edges and their truth (one place)."""
from __future__ import annotations

import numpy as np

from airr.mtf import mtf_difference
from airr.mtf.synthetic import edge_image, edge_mtf_crossing, edge_mtf_truth


def truth_mtf50(angle_deg: float, width_px: float, psf: str = "gaussian", level: float = 0.5) -> float:
    """Frequency (cycles/px) where the analytic MTF falls to ``level``."""
    return edge_mtf_crossing(angle_deg, width_px=width_px, psf=psf, level=level)


def max_error_to_nyquist(freq_px: np.ndarray, mtf: np.ndarray, angle_deg: float, width_px: float,
                         psf: str = "gaussian") -> float:
    truth = edge_mtf_truth(freq_px, angle_deg, width_px=width_px, psf=psf)
    return mtf_difference((freq_px, mtf), (freq_px, truth), f_max=0.5)


__all__ = ["edge_image", "edge_mtf_truth", "truth_mtf50", "max_error_to_nyquist"]
