"""``model=`` and ``scene`` in the fit: which model images each capture, and that its knobs
reach the renders (airr/fit/models.py, airr.fit.problem.build_problem)."""
from __future__ import annotations

import dataclasses

import numpy as np
import pytest
import torch
from hydra import compose, initialize_config_dir

from airr.fit.app import CONF_DIR, _load_data
from airr.fit.data import load_fit_data
from airr.fit.problem import build_problem
from airr.fit.rendering import render as _render
from airr.model import ModelSetting
from airr.render.api import render_midair
from airr.scene import SceneConfig
from tests.fit.conftest import read_results, run_fit


#: A tiny inline dataset (32 px, 0 and 20 deg): builds in a few seconds.
TINY = ["experiment=smoke", "data.inline.spp=256", "progress=false"]


def _compose(overrides=()):
    with initialize_config_dir(config_dir=str(CONF_DIR), version_base="1.3"):
        return compose(config_name="fit", overrides=list(overrides))


def _problem(overrides):
    cfg = _compose(overrides)
    return build_problem(_load_data(cfg), cfg)


@pytest.fixture(scope="module")
def bundled_default():
    cfg = _compose()
    data = load_fit_data(None)
    return data, build_problem(data, cfg)


def test_the_default_fit_scene_is_the_datasets_with_the_fits_sampling(bundled_default):
    """Same resolved scene as before conf/scene and model= existed (the manifest's scene,
    the captures' field of view at 64 px, 32 spp, seed 1, a 4096-texel source), with the
    fit's source blur (render.edge_blur_mm)."""
    data, problem = bundled_default
    expected = data.scene.replace(
        image_size_mm=12.8, resolution=64, spp=32, seed=1, observation_angle_deg=0.0, floating_distance_mm=50.0,
        source_texture_resolution=4096, edge_blur_mm=0.2,
    )
    assert problem.scene == expected
    assert problem.model_requested == "rendered"
    assert set(problem.models) == set(problem.targets)
    for pm in problem.models.values():
        assert pm.setting == ModelSetting(kind="rendered", spp=32, resolution=64, k_lobes=10.0)


@pytest.mark.slow
def test_the_default_models_render_bit_for_bit_what_the_scene_renders(bundled_default):
    _, problem = bundled_default
    for angle, dist in [(0.0, 250.0), (30.0, 50.0)]:
        with torch.no_grad():
            ours = _render(problem, angle, dist, 1200.0, 0.5, 0.8)
            before = render_midair(problem.scene_for(angle, dist), 1200.0, 0.5, 0.8)
            ref = _render(problem, angle, dist, 1200.0, 0.5, 0.8, spp=64)
            ref_before = render_midair(problem.scene_for(angle, dist), 1200.0, 0.5, 0.8, spp=64)
        assert torch.equal(ours, before)
        assert torch.equal(ref, ref_before)


@pytest.mark.slow
def test_the_models_knobs_reach_the_fits_renders():
    problem = _problem([*TINY, "model.k_lobes=4", "render.spp=16", "model.angle_dependent_shift=false"])
    assert problem.scene.k_lobes == 4.0 and problem.scene.spp == 16
    pm = problem.models[(20.0, 50.0)]
    assert (pm.setting.k_lobes, pm.setting.spp, pm.setting.angle_dependent_shift) == (4.0, 16, False)
    scene = problem.scene_for(20.0, 50.0)
    with torch.no_grad():
        ours = _render(problem, 20.0, 50.0, 1200.0, 0.5, 0.8)
        expected = render_midair(scene.replace(k_lobes=4.0, spp=16, angle_dependent_shift=False), 1200.0, 0.5, 0.8)
        default = render_midair(scene.replace(k_lobes=10.0, spp=16, angle_dependent_shift=True), 1200.0, 0.5, 0.8)
    assert torch.equal(ours, expected)
    assert not torch.equal(ours, default)


@pytest.mark.slow
def test_render_resolution_sets_the_fit_grid():
    # 64 px captures; render.resolution 32: binned 2 x 2
    problem = _problem([*TINY, "data.inline.resolution=64", "render.resolution=32"])
    assert problem.scene.resolution == 32
    assert all(pm.setting.resolution == 32 for pm in problem.models.values())
    assert all(t.image.shape == (32, 32) for t in problem.targets.values())
    with torch.no_grad():
        assert _render(problem, 0.0, 50.0, 1200.0, 0.5, 0.8).shape == (32, 32)


@pytest.mark.slow
def test_a_scene_change_reaches_the_fit_scene():
    problem = _problem([*TINY, "scene.source_texture_resolution=1024", "scene.dark_level=0.2"])
    assert problem.scene.source_texture_resolution == 1024 and problem.scene.dark_level == 0.2


@pytest.mark.slow
def test_analytic_images_0_degrees_and_falls_back_to_the_renderer_when_oblique():
    problem = _problem([*TINY, "model=analytic"])
    zero, oblique = problem.models[(0.0, 50.0)], problem.models[(20.0, 50.0)]
    assert zero.setting.kind == "analytic" and problem.models[(0.0, 250.0)].setting.kind == "analytic"
    assert oblique.setting == zero.setting.replace(kind="rendered")
    assert "valid only at observation angle 0" in oblique.reason and "renderer" in oblique.reason
    from airr.reduced import render_midair_analytic

    with torch.no_grad():
        img = _render(problem, 0.0, 50.0, 1200.0, 0.5, 0.8)
        ref = render_midair_analytic(problem.scene_for(0.0, 50.0), 1200.0, 0.5, 0.8, oversample=2)
    assert torch.equal(img, ref)


@pytest.mark.slow
def test_auto_picks_per_capture_and_says_why():
    """At a tolerance of 0.03 (32 px, the initial a = 1000, c = 0.4 mm): the analytic model at
    0 deg (its error ~0.013, the cheapest candidate), a rendered setting at 20 deg where the
    analytic one is skipped as invalid."""
    problem = _problem([*TINY, "model=auto", "model.tolerance=0.03"])
    assert problem.model_requested == "auto"
    for key in [(0.0, 50.0), (0.0, 250.0)]:
        pm = problem.models[key]
        assert pm.setting.kind == "analytic" and pm.setting.resolution == 32, pm.reason
        assert pm.choice is not None and pm.choice.passed and "Picked 'analytic" in pm.reason
    pm = problem.models[(20.0, 50.0)]
    assert pm.setting.kind == "rendered" and pm.setting.resolution == 32
    assert "skipped (the analytic model is valid only at observation angle 0" in pm.reason
    rec = pm.to_dict()
    assert rec["auto"]["passed"] and rec["auto"]["mtf_error"] <= rec["auto"]["effective_tolerance"]
    assert [r["name"] for r in rec["auto"]["candidates"]][-1] == pm.choice.setting.name()
    assert pm.setting == pm.choice.setting.replace(resolution=32)


# --- a whole run with the analytic model ---------------------------------------------------------

#: Truth of the analytic run's captures (rendered at 1024 spp, 32 px, 0 and 20 deg).
TRUTH = {"c_mm": 0.5, "a": 1200.0, "mu": 0.8}


@pytest.fixture(scope="module")
def analytic_run(tmp_path_factory):
    base = tmp_path_factory.mktemp("analytic")
    out = base / "run"
    proc = run_fit(
        ["experiment=smoke", "model=analytic", "data.inline.spp=1024", "data.inline.a=[1200,1100]",
         "data.inline.mu=[0.8,0.75]", "plots=false", f"hydra.run.dir={out}"],
        base,
    )
    assert proc.returncode == 0, proc.stderr[-3000:]
    return out


@pytest.mark.slow
def test_model_analytic_recovers_a_and_c_at_0_degrees(analytic_run):
    """Noise-light captures (1024 spp) of the renderer; the analytic model fits stage 1.

    Measured: a +0.03%, c_mm +0.8%, mu -0.0005 (32 px). Tolerances: the issue's targets
    (a 3%, c 5%, mu 0.01); the analytic MTF is within ~0.013 of the renderer's at 0 deg.
    """
    res = read_results(analytic_run)
    zero = res["angles"][0]
    assert zero["observation_angle_deg"] == 0.0
    assert zero["a"] == pytest.approx(TRUTH["a"], rel=0.03)
    assert res["c_mm"] == pytest.approx(TRUTH["c_mm"], rel=0.05)
    assert zero["mu"] == pytest.approx(TRUTH["mu"], abs=0.01)


@pytest.mark.slow
def test_model_analytic_records_and_logs_the_oblique_fallback(analytic_run):
    res = read_results(analytic_run)
    assert res["model"]["requested"] == "analytic"
    kinds = {(c["observation_angle_deg"], c["floating_distance_mm"]): c["setting"]["kind"] for c in res["model"]["captures"]}
    assert kinds == {(0.0, 50.0): "analytic", (0.0, 250.0): "analytic", (20.0, 50.0): "rendered"}
    oblique = [c for c in res["model"]["captures"] if c["observation_angle_deg"] == 20.0][0]
    assert "valid only at observation angle 0" in oblique["reason"]
    assert res["scene"]["source_texture_resolution"] == 4096 and res["scene"]["resolution"] == 32
    log = (analytic_run / "airr-fit.log").read_text()
    assert "uses the renderer with the same knobs" in log


@pytest.mark.slow
def test_the_fit_blurs_its_source_edge_and_puts_the_blur_mtf_on_the_targets(bundled_default):
    """render.edge_blur_mm: the fit's scene shows the edge blurred by sigma and every target
    curve is the capture's times exp(-2 pi^2 (sigma cos theta)^2 f^2); 0 turns both off."""
    import numpy as np

    from airr.fit.data import FitDataError
    from airr.scene import edge_blur_mtf

    data, problem = bundled_default
    sharp = build_problem(data, _compose(["render.edge_blur_mm=0"]))
    assert problem.scene.edge_blur_mm == 0.2 and sharp.scene.edge_blur_mm == 0.0
    # null (the default) is 0.2 with the surrogate and 0 with the exact estimator's search
    assert build_problem(data, _compose(["mtf=exact"])).scene.edge_blur_mm == 0.0
    assert build_problem(data, _compose(["mtf=exact", "render.edge_blur_mm=0.1"])).scene.edge_blur_mm == 0.1
    f = problem.frequencies.numpy()
    for (angle, dist), t in problem.targets.items():
        assert np.allclose(t.mtf, sharp.targets[(angle, dist)].mtf * edge_blur_mtf(f, 0.2, angle), atol=1e-12)
    with pytest.raises(FitDataError, match="render.edge_blur_mm"):
        build_problem(data, _compose(["render.edge_blur_mm=-0.1"]))


@pytest.mark.slow
def test_auto_picks_are_checkpointed_and_a_rerun_takes_them(tmp_path):
    """model=auto chooses once: the picks go into checkpoint.json, and the same command run
    again takes them from there (it says so) and ends with the same results."""
    import json

    out = tmp_path / "run"
    args = [*TINY, "model=auto", "model.tolerance=0.03", f"hydra.run.dir={out}"]
    first = run_fit(args, tmp_path)
    assert first.returncode == 0, first.stderr[-3000:]
    r1 = read_results(out)
    ck = json.loads((out / "checkpoint.json").read_text())
    assert set(ck["models"]) == {"0|50", "0|250", "20|50"}
    assert ck["models"]["0|50"] == r1["model"]["captures"][0]
    # a rerun after a crash in stage 1: the picks stay, the stages run again
    ck["joint"], ck["per_angle"], ck["reflectance"] = None, {}, {}
    (out / "checkpoint.json").write_text(json.dumps(ck))
    (out / "results.json").unlink()
    again = run_fit(args, tmp_path)
    assert again.returncode == 0, again.stderr[-3000:]
    log = (out / "airr-fit.log").read_text()
    assert "the picks recorded in" in log and "not chosen again" in log
    r2 = read_results(out)
    assert r2["model"]["captures"] == r1["model"]["captures"]
    assert r2["c_mm"] == pytest.approx(r1["c_mm"], rel=1e-6)
    for e1, e2 in zip(r1["angles"], r2["angles"]):
        assert e2 == pytest.approx(e1, rel=1e-6)


def test_known_auto_picks_are_not_chosen_again(monkeypatch):
    import airr.fit.models as fm

    scene = SceneConfig(resolution=32)
    record = {"observation_angle_deg": 0.0, "floating_distance_mm": 50.0, "name": "analytic os2 K10 32px",
              "setting": dataclasses.asdict(ModelSetting(kind="analytic", resolution=32)),
              "reason": "model=auto at 0 deg, 50 mm: picked before."}

    def no_choosing(*args, **kwargs):
        raise AssertionError("chose again")

    monkeypatch.setattr(fm, "resolve_setting", no_choosing)
    models = fm.resolve_point_models(ModelSetting(kind="auto"), {(0.0, 50.0): scene}, 32, 1000.0, 0.4, 0.7,
                                     method="surrogate", f_max=1.0, known={"0|50": record})
    pm = models[(0.0, 50.0)]
    assert pm.setting == ModelSetting(kind="analytic", resolution=32) and pm.to_dict() == record
    with pytest.raises(AssertionError, match="chose again"):  # an unknown capture is chosen
        fm.resolve_point_models(ModelSetting(kind="auto"), {(0.0, 250.0): scene}, 32, 1000.0, 0.4, 0.7,
                                method="surrogate", f_max=1.0, known={"0|50": record})


def test_the_surface_ghost_is_added_to_the_fits_curves_where_the_captures_hold_it():
    from airr.fit.rendering import surface_ghost_image

    problem = _problem(TINY)  # inline captures: airr-synth's default, the ghost included
    assert problem.scene.surface_reflection
    ghost = surface_ghost_image(problem, 0.0, 50.0)
    assert ghost is not None and ghost.shape == (32, 32)
    assert float(ghost.mean()) > 0.0  # a veil of light, not a zero image
    from airr.fit.rendering import smoothed_ghost

    kept = smoothed_ghost(problem, 0.0, 50.0)
    assert smoothed_ghost(problem, 0.0, 50.0) is kept  # rendered once per scene, cached
    assert np.array_equal(surface_ghost_image(problem, 0.0, 50.0).numpy(), ghost.numpy())
    off = _problem([*TINY, "scene.surface_reflection=false"])
    assert surface_ghost_image(off, 0.0, 50.0) is None
