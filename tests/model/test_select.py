"""``model=auto`` (airr.model.select_model) on two scenes that need different settings, and the
model settings' contract ("Model selection")."""
from __future__ import annotations

import math

import pytest
import torch

import airr
from airr.model import ModelSetting, default_candidates, measure_reference, render, select_model, setting_from_mapping

#: 64 px, so that each test runs in seconds; the reference is 1024 spp (two 512-spp halves).
RES = 64
#: Measured at 64 px against the 1024-spp reference: the renderer's MTF noise is ~0.036 at
#: 16 spp, ~0.023-0.03 at 64 spp, ~0.013 at 256 spp; the analytic model is 0.0065 off at 0 deg.
#: 0.03 separates them with margin on both sides.
TOLERANCE = 0.03


@pytest.fixture(scope="module")
def normal_scene() -> tuple[airr.SceneConfig, tuple[float, float, float]]:
    return airr.SceneConfig(resolution=RES, floating_distance_mm=100.0), (600.0, 0.3, 0.8)


@pytest.fixture(scope="module")
def oblique_scene() -> tuple[airr.SceneConfig, tuple[float, float, float]]:
    """30 deg at L = 50 mm with a large corner (c = 1 mm) and a narrow lobe (a = 3000): the ray
    shift dominates the blur, so the normal-incidence shift tables are visibly wrong (measured
    0.066 off at 1024 spp, against a reference noise floor of 0.0035)."""
    return airr.SceneConfig(resolution=RES, floating_distance_mm=50.0, observation_angle_deg=30.0), (3000.0, 1.0, 0.8)


@pytest.mark.slow
def test_auto_picks_the_analytic_model_at_normal_incidence(normal_scene):
    scene, (a, c, mu) = normal_scene
    choice = select_model(scene, a, c, mu, tolerance=TOLERANCE)
    assert choice.passed
    assert choice.setting.kind == "analytic"
    assert choice.mtf_error <= TOLERANCE
    # everything tried before it was cheaper by estimate and failed
    assert choice.table[-1].setting.kind == "analytic"
    for row in choice.table[:-1]:
        assert not row.passed and row.mtf_error > TOLERANCE
        assert row.cost_estimate_s <= choice.table[-1].cost_estimate_s
    assert choice.reason.startswith("Picked 'analytic os2 K10'")
    assert f"within the tolerance {TOLERANCE:.4f}" in choice.reason
    assert "Cheaper settings failed: 'rendered spp16" in choice.reason
    assert "noise floor" in choice.reason


@pytest.mark.slow
def test_auto_needs_the_renderer_with_angle_dependent_tables_when_oblique(oblique_scene):
    scene, (a, c, mu) = oblique_scene
    # exhaustive: measure every candidate, so the table shows all of them (the pick is the same)
    choice = select_model(scene, a, c, mu, tolerance=TOLERANCE, exhaustive=True)
    assert choice.passed
    assert choice.setting.kind == "rendered"
    assert choice.setting.angle_dependent_shift
    skipped = [r for r in choice.table if r.skipped]
    assert [r.setting.kind for r in skipped] == ["analytic"]  # never run, never picked off 0 deg
    assert skipped[0].skipped == "the analytic model is valid only at observation angle 0, not 30 deg"
    normal_tables = [r for r in choice.table if not r.skipped and not r.setting.angle_dependent_shift]
    assert len(normal_tables) == 4 and all(r.mtf_error > 1.5 * TOLERANCE for r in normal_tables)
    assert choice.reason.startswith("Picked 'rendered spp")
    assert "Cheaper settings failed: 'rendered spp16 K10 -adsh' had error" in choice.reason


@pytest.mark.slow
def test_low_lobe_truncation_fails_and_the_reference_floor_is_reported(normal_scene):
    """K = 2 truncates the sinc² lobe visibly (measured 0.075 off): with only K = 2 and K = 10
    offered, the K = 10 setting is picked, and a tolerance below the reference's own noise
    floor is raised to that floor, which the reason says."""
    scene, (a, c, mu) = normal_scene
    ref = measure_reference(scene, a, c, mu)
    assert 0 < ref.noise_floor < 0.02
    cands = [ModelSetting(spp=256, k_lobes=2.0), ModelSetting(spp=256, k_lobes=10.0)]
    choice = select_model(scene, a, c, mu, tolerance=TOLERANCE, candidates=cands, reference=ref)
    assert choice.setting.k_lobes == 10.0
    assert choice.table[0].mtf_error > 2 * TOLERANCE
    tiny = select_model(scene, a, c, mu, tolerance=1e-4, candidates=[ModelSetting(kind="analytic")], reference=ref)
    assert tiny.effective_tolerance == pytest.approx(ref.noise_floor)
    assert "below the reference's own noise floor" in tiny.reason


@pytest.mark.parametrize("tolerance", [0.0, -0.1, 1.0, math.nan, "x", True])
def test_bad_tolerance_raises(normal_scene, tolerance):
    scene, (a, c, mu) = normal_scene
    with pytest.raises(ValueError, match=r"airr.model.select_model\(\): tolerance="):
        select_model(scene, a, c, mu, tolerance=tolerance)


def test_bad_method_and_empty_candidates_raise(normal_scene):
    scene, (a, c, mu) = normal_scene
    with pytest.raises(ValueError, match="method='fast' is unknown"):
        select_model(scene, a, c, mu, method="fast")
    ref = measure_reference(scene.replace(resolution=32), a, c, mu, setting=ModelSetting(spp=8))
    with pytest.raises(ValueError, match="candidates is empty"):
        select_model(scene.replace(resolution=32), a, c, mu, candidates=[], reference=ref)
    with pytest.raises(ValueError, match="compare like with like"):
        select_model(scene.replace(resolution=32), a, c, mu, reference=ref, method="surrogate")


def test_analytic_setting_refuses_oblique_scenes(oblique_scene):
    scene, (a, c, mu) = oblique_scene
    setting = ModelSetting(kind="analytic")
    assert "valid only at observation angle 0" in setting.why_invalid(scene)
    with pytest.raises(ValueError, match="cannot image this scene"):
        render(setting, scene, a, c, mu)
    assert setting.why_invalid(scene.replace(observation_angle_deg=0.0)) is None


def test_apply_copies_the_knobs_onto_the_scene():
    scene = airr.SceneConfig(resolution=128, spp=64)
    s = ModelSetting(spp=16, resolution=32, k_lobes=4.0, effective_area=False, angle_dependent_shift=False,
                     stray_paths=True)
    out = s.apply(scene)
    assert (out.spp, out.resolution, out.k_lobes) == (16, 32, 4.0)
    assert (out.effective_area, out.angle_dependent_shift, out.stray_paths) == (False, False, True)
    assert scene.resolution == 128  # a copy
    assert ModelSetting().apply(scene).resolution == 128  # None: the scene's
    assert s.name() == "rendered spp16 K4 32px +stray -area -adsh"


def test_render_dispatches_to_both_kinds():
    scene = airr.SceneConfig(resolution=16, spp=4)
    a = torch.tensor(600.0, requires_grad=True)
    for kind in ("rendered", "analytic"):
        img = render(ModelSetting(kind=kind), scene, a, 0.3, 0.8)
        assert img.shape == (16, 16)
        (g,) = torch.autograd.grad(img.sum(), a)
        assert torch.isfinite(g)


def test_cost_estimate_orders_the_defaults():
    scene = airr.SceneConfig(resolution=64)
    cands = default_candidates(scene)
    k10 = [s.cost_estimate_s(scene) for s in cands if s.kind == "rendered" and s.k_lobes == 10.0]
    assert k10 == sorted(k10) and len(k10) == 8
    assert [s.spp for s in cands if s.k_lobes == 20.0] == [256, 1024]
    # K costs the renderer nothing: a K = 20 render is estimated like the K = 10 one
    assert ModelSetting(spp=256, k_lobes=20.0).cost_estimate_s(scene) == ModelSetting(spp=256).cost_estimate_s(scene)
    assert ModelSetting(spp=64, stray_paths=True).cost_estimate_s(scene) > ModelSetting(spp=64).cost_estimate_s(scene)


@pytest.mark.parametrize(
    ("fields", "message"),
    [
        ({"kind": "mc"}, "kind='mc' is unknown"),
        ({"spp": 0}, "spp=0 must be an integer >= 1"),
        ({"spp": True}, r"^airr\.model\.ModelSetting: spp=True must be an integer >= 1$"),
        ({"oversample": 2.0}, r"oversample=2\.0 must be an integer >= 1$"),
        ({"resolution": 4}, r"resolution=4 must be None or an integer >= 8$"),
        ({"tolerance": 1.0}, r"tolerance=1\.0 must be a finite number > 0 and < 1$"),
        ({"k_lobes": -1.0}, "k_lobes=-1.0 must be a number > 0"),
        ({"kind": "analytic", "stray_paths": True}, "has no stray paths"),
        ({"colour": 1}, "unknown field"),
    ],
)
def test_bad_setting_raises(fields, message):
    with pytest.raises(ValueError, match=message):
        setting_from_mapping(fields)


@pytest.mark.slow
def test_a_tight_tolerance_when_oblique_needs_the_wider_lobe_truncation(oblique_scene):
    """At 0.01 the K = 10 renders level off just above the tolerance (measured 0.0108-0.011,
    the truncation's own error, not noise): the pick is a K = 20 render."""
    scene, (a, c, mu) = oblique_scene
    choice = select_model(scene, a, c, mu, tolerance=0.01)
    assert choice.passed and choice.setting.kind == "rendered"
    assert choice.setting.k_lobes == 20.0 and choice.setting.angle_dependent_shift
    k10 = [r for r in choice.table if not r.skipped and r.setting.k_lobes == 10.0 and r.setting.angle_dependent_shift]
    assert k10 and all(r.mtf_error > 0.01 for r in k10)
    assert choice.reason.startswith("Picked 'rendered spp") and "K20'" in choice.reason.split(":")[0]
