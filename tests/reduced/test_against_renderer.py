"""The reduced model is the renderer's independent check at 0 degrees: image by image, within
the renders' own Monte Carlo noise; and it is shown failing where it must (oblique views).

Cost: the three parity cases render 63 M samples each (12 seeds of 1280 spp at 64², of 320
at 128²); the renderer does about 4 M samples/s on 2 idle cores, so about 16 s a case and
under a minute for the file (measured on the shared 2-core machine at load 14: 4.3 min for
100 M samples a case).
"""
from __future__ import annotations

import functools

import numpy as np
import pytest
import torch

import airr
from airr.mtf import mtf_difference, slanted_edge_mtf
from airr.reduced import render_midair_analytic
from airr.reduced.gain import retro_gain_map
from airr.reduced.otf import luminance_factor
from airr.render.parity import parity_statistics

A, C_MM, MU = 600.0, 0.3, 0.8
#: The fit's scene (airr.fit.problem.build_problem on the bundled data: 64 px of 0.2 mm,
#: d_rr = 400 mm, the 4096-texel source) and airr-synth's (conf/synth.yaml: 128 px).
FIT = dict(
    floating_distance_mm=50.0, retroreflector_distance_mm=400.0, image_size_mm=12.8, resolution=64,
    source_texture_resolution=4096,
)
SYNTH = dict(FIT, resolution=128)
#: (id, scene fields, a, c_mm, mu, seeds, spp, bin): airr-synth's 128² renders are compared
#: binned 2 x 2 to the fit's grid, as the fit bins its captures (airr.fit.stages.bin_image). c a / (pi R) = 0.18 is the weak-shift regime where a
#: small image mismatch moves a fitted c far; 0.2 mm is the fit's default source blur.
CASES = [
    ("fit-a1400-c0.5", FIT, 1400.0, 0.5, 0.85, 12, 1280, 1),
    ("fit-weak-a1400-c0.18-blur0.2", dict(FIT, edge_blur_mm=0.2), 1400.0, 0.18, 0.85, 12, 1280, 1),
    ("synth-a1400-c0.5", SYNTH, 1400.0, 0.5, 0.85, 12, 320, 2),
]
#: Bounds. chi2/dof: its expectation nu / (nu - 2) (se from the seeds: t statistics) within 4
#: standard deviations. That expectation assumes normal per-seed pixel means; with few
#: samples per pixel the sinc² tails make them skewed and the chi2 high without any model
#: error (measured at 128², unbinned: z +4.9 at 12 x 320 spp, +4.3 at 8 x 640, +1.0 at
#: 12 x 512, +1.2 at 16 x 2048: not growing with the samples, so not a systematic), hence
#: >= 1280 samples a seed per compared pixel; edge bins and bright plateau within 4 standard errors (about 20
#: bins: a 4-sigma outlier by chance has odds ~1e-3). MTF: 0.003 for f <= 1 lp/mm (measured:
#: 0.0007-0.0017 at 16 x 2048 spp, 64 px; the normal-incidence gain adds 0.0005).
MAX_Z = 4.0
MTF_TOL = 0.003


@functools.lru_cache(maxsize=None)
def _case(case_id: str):
    _, fields, a, c, mu, n_seeds, spp, b = next(x for x in CASES if x[0] == case_id)
    scene = airr.SceneConfig(**fields)
    renders = np.stack(
        [airr.render_midair(scene, a, c, mu, spp=spp, seed=1000 + k).numpy().astype(np.float64) for k in range(n_seeds)]
    )
    model = render_midair_analytic(scene, torch.tensor(a, dtype=torch.float64), c, mu).numpy()
    n = scene.resolution // b
    renders = renders.reshape(n_seeds, n, b, n, b).mean(axis=(2, 4))
    model = model.reshape(n, b, n, b).mean(axis=(1, 3))
    return scene.replace(resolution=n), renders, model, mu


@pytest.mark.slow
@pytest.mark.parametrize("case_id", [c[0] for c in CASES])
def test_reduced_model_matches_averaged_renders_within_their_noise(case_id):
    scene, renders, model, _ = _case(case_id)
    r = parity_statistics(renders, model, scene)
    msg = f"{case_id}: {r.summary()}"
    assert abs(r.chi2_z) < MAX_Z, msg
    assert r.edge_z < MAX_Z, msg  # no systematic edge-column residual
    # and no gross one where the bins are noisy (0.1 mm bins at 128 px: 1.1e-3 measured at 6 k spp)
    assert r.edge_residual < 3e-3, msg
    assert abs(r.gain_difference) < MAX_Z * r.gain_se, msg
    assert r.mtf_max_difference < MTF_TOL, msg


@pytest.mark.slow
def test_the_parity_check_sees_the_normal_incidence_gain():
    """The check is not blind: the model with R_bs T_bs mu (2/3) (1 - F0)² in place of the
    per-pixel gain (the renderer's area table along tilted camera rays) is 0.064 % too bright
    (measured), which the same renders reject by far."""
    scene, renders, model, mu = _case(CASES[0][0])
    old = model / retro_gain_map(scene, mu, dtype=torch.float64).numpy() * luminance_factor(scene, mu)
    r = parity_statistics(renders, old, scene)
    assert r.chi2_z > 10.0 and abs(r.gain_difference) > 10.0 * r.gain_se, r.summary()


def test_parity_statistics_refuses_too_few_seeds():
    scene = airr.SceneConfig(resolution=16)
    with pytest.raises(ValueError, match=r"airr.render.parity.parity_statistics\(\): renders of shape \(3, 16, 16\)"):
        parity_statistics(np.ones((3, 16, 16)), np.ones((16, 16)), scene)


def _mtf_gap(rendered: np.ndarray, analytic: np.ndarray, pitch: float, f_max: float = 1.0) -> float:
    return mtf_difference(slanted_edge_mtf(analytic, pitch), slanted_edge_mtf(rendered, pitch), f_max)


@pytest.mark.slow
def test_reduced_model_fails_at_oblique_observation():
    """At 30 degrees foreshortening and the angle-dependent shift and area change the image:
    the 0-degree model is off by far more than the tolerance (and refuses the scene itself)."""
    scene = airr.SceneConfig(floating_distance_mm=50.0, spp=256, observation_angle_deg=30.0)
    with pytest.raises(ValueError, match="valid only at observation_angle_deg=0"):
        render_midair_analytic(scene, A, C_MM, MU)
    rendered = airr.render_midair(scene, A, C_MM, MU).numpy()
    analytic = render_midair_analytic(scene.replace(observation_angle_deg=0.0), A, C_MM, MU).detach().numpy()
    assert _mtf_gap(rendered, analytic, scene.pixel_pitch_mm) > 0.05
