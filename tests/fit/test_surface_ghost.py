"""Stage 3 (Eq. 8) and the captures agree on the sheet's surface-reflection ghost."""
from __future__ import annotations

import pytest
from hydra import compose, initialize_config_dir
from omegaconf import OmegaConf

from airr.fit.app import CONF_DIR, _load_data
from airr.fit.problem import build_problem
from airr.fit.stages import fit_reflectance, source_view
from airr.render.stray import surface_ghost_ratio

#: The smoke experiment's inline dataset (32 px; c 0.5 mm, a 1200 and mu 0.8 at 0 deg) at
#: enough samples that the ratio's noise (~0.1 %) is far below the ghost's share (1.6 %).
SMOKE = ["experiment=smoke", "data.inline.spp=256", "render.spp=64", "render.source_spp=64", "progress=false"]


def _compose(overrides):
    with initialize_config_dir(config_dir=str(CONF_DIR), version_base="1.3"):
        return compose(config_name="fit", overrides=list(overrides))


@pytest.mark.slow
def test_stage3_models_the_ghost_the_captures_hold():
    """The captures hold the ghost (surface_reflection, the default) and so does the fit's
    Eq. 8: mu comes back at the truth. A fit that leaves it out (scene.surface_reflection=
    false) on the same captures reads the ghost's ratio g as mu: + g / (d ratio / d mu), 0.033
    here (d_rr = 150 mm, the smoke scene's: a shorter sheet distance concentrates the veil;
    0.013 at the bundled d_rr = 400 mm)."""
    cfg = OmegaConf.to_object(_compose(SMOKE))
    data = _load_data(_compose(SMOKE))
    assert data.scene.surface_reflection
    problem = build_problem(data, cfg)
    fit = fit_reflectance(problem, cfg.stages.reflectance, 0.0, 1200.0, 0.5, 0.5, source_spp=cfg.render.source_spp)
    mu = fit.params["mu"]
    assert mu == pytest.approx(0.8, abs=0.004)
    ghost = surface_ghost_ratio(
        problem.scene_for(0.0, problem.shortest_mm), source_view(problem, 0.0, int(cfg.render.source_spp)),
        problem.target(0.0, problem.shortest_mm).mask,
    )  # the value stage 3 added (cached)
    slope = (fit.components["ratio_rendered"] - ghost) / mu
    cfg_off = OmegaConf.to_object(_compose(SMOKE + ["scene.surface_reflection=false"]))
    problem_off = build_problem(data, cfg_off)
    assert not problem_off.scene.surface_reflection
    mu_off = fit_reflectance(problem_off, cfg_off.stages.reflectance, 0.0, 1200.0, 0.5, 0.5,
                             source_spp=cfg_off.render.source_spp).params["mu"]
    assert ghost / slope > 0.01
    assert mu_off - mu == pytest.approx(ghost / slope, abs=0.002), (mu, mu_off, ghost, slope)


@pytest.mark.parametrize("mu_true", [0.5, 0.9])
def test_the_mtf_stages_render_at_the_captures_mu_so_the_ghost_has_its_share(mu_true):
    """The ghost the fit adds does not scale with mu while the retro image does: rendered at
    retroreflector.mu (0.8) instead of the captures' mu, the ghost's share of the fit's image
    is not the captures'. estimate_render_mu reads mu from Eq. 8 (linear in mu) before the
    MTF stages, here from a start 20 % off in a and c_mm; the 0.02 allows for the ratio's
    weak dependence on a and c_mm and the 256-spp captures' noise. Points at other angles
    keep retroreflector.mu, and the checkpoint record carries the value."""
    from airr.fit.rendering import render_mu
    from airr.fit.stages import estimate_render_mu

    over = [*SMOKE, f"data.inline.mu=[{mu_true},0.75]", "retroreflector.mu=0.8"]
    cfg = OmegaConf.to_object(_compose(over))
    problem = build_problem(_load_data(_compose(over)), cfg)
    assert render_mu(problem, 0.0) == 0.8  # before the estimate: the config's start
    mu = estimate_render_mu(problem, 0.0, 1200.0 * 1.2, 0.5 / 1.2, source_spp=cfg.render.source_spp)
    assert mu == pytest.approx(mu_true, abs=0.02)
    assert render_mu(problem, 0.0) == mu and render_mu(problem, 20.0) == 0.8
    record = problem.state.record([(0.0, 50.0), (0.0, 250.0)])
    assert record["render_mu"] == {"0|50": [mu], "0|250": [mu]}
    fresh = build_problem(_load_data(_compose(over)), cfg)
    fresh.state.load(record)
    assert render_mu(fresh, 0.0) == mu


def test_without_a_ghost_the_render_mu_is_left_alone():
    from airr.fit.rendering import render_mu
    from airr.fit.stages import estimate_render_mu

    over = [*SMOKE, "scene.surface_reflection=false"]
    cfg = OmegaConf.to_object(_compose(over))
    problem = build_problem(_load_data(_compose(over)), cfg)
    assert estimate_render_mu(problem, 0.0, 1200.0, 0.5, source_spp=cfg.render.source_spp) is None
    assert render_mu(problem, 0.0) == problem.mu_render and problem.state.render_mu == {}
