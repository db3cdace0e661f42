"""The reduced model is the renderer's independent check at 0 degrees (issue 6), and is
shown failing where it must (oblique observation)."""
from __future__ import annotations

import numpy as np
import pytest

import airr
from airr.mtf import mtf_difference, slanted_edge_mtf
from airr.reduced import render_midair_analytic
from airr.render import luminance_ratio

A, C_MM, MU = 600.0, 0.3, 0.8
#: 256 spp on 128 x 128 px: the renderer's MTF noise below 1 lp/mm is then ~0.005.
SPP = 256


def _mtf_gap(rendered: np.ndarray, analytic: np.ndarray, pitch: float, f_max: float = 1.0) -> float:
    return mtf_difference(slanted_edge_mtf(analytic, pitch), slanted_edge_mtf(rendered, pitch), f_max)


@pytest.mark.slow
@pytest.mark.parametrize("floating_distance_mm", [50.0, 250.0])
def test_reduced_model_matches_the_renderer_at_normal_incidence(floating_distance_mm):
    """Same ROI, same estimator: MTF up to 1 lp/mm within 0.02 (measured: 0.007-0.014)."""
    scene = airr.SceneConfig(floating_distance_mm=floating_distance_mm, spp=SPP)
    rendered = airr.render_midair(scene, A, C_MM, MU).numpy()
    analytic = render_midair_analytic(scene, A, C_MM, MU).detach().numpy()
    assert _mtf_gap(rendered, analytic, scene.pixel_pitch_mm) < 0.02
    # and the luminance ratio (Eq. 8, the default bright region) within 1%
    src = airr.render_source(scene).numpy()
    mask = airr.render.bright_mask(src, scene.pixel_pitch_mm)
    assert luminance_ratio(analytic, src, mask) == pytest.approx(luminance_ratio(rendered, src, mask), rel=0.01)


@pytest.mark.slow
def test_reduced_model_fails_at_oblique_observation():
    """At 30 degrees foreshortening and the angle-dependent shift and area change the image:
    the 0-degree model is off by far more than the tolerance (and refuses the scene itself)."""
    scene = airr.SceneConfig(floating_distance_mm=50.0, spp=SPP, observation_angle_deg=30.0)
    with pytest.raises(ValueError, match="valid only at observation_angle_deg=0"):
        render_midair_analytic(scene, A, C_MM, MU)
    rendered = airr.render_midair(scene, A, C_MM, MU).numpy()
    analytic = render_midair_analytic(scene.replace(observation_angle_deg=0.0), A, C_MM, MU).detach().numpy()
    assert _mtf_gap(rendered, analytic, scene.pixel_pitch_mm) > 0.05
