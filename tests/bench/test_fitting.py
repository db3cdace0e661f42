"""airr.bench.fitting / param_error / fit_stability: the reduced fit, its errors, the studies' rows and chart."""
from __future__ import annotations

import math

import pytest
from omegaconf import OmegaConf

from airr.bench.fitting import (
    TOLERANCES,
    FitEstimate,
    ParamErrors,
    compose,
    fit_config,
    param_errors,
    reduced_fit,
    restrict_angles,
    synth_config,
)
from airr.bench.param_error import setting_overrides
from airr.data.synth import AngleTruth, GroundTruth
from airr.model import ModelSetting

TRUTH = GroundTruth(c_mm=0.5, angles=(AngleTruth(0.0, 1200.0, 0.8), AngleTruth(20.0, 1100.0, 0.75)))


def test_param_errors_known_answer_and_the_tolerances():
    est = FitEstimate(c_mm=0.52, a={0.0: 1230.0, 20.0: 1100.0}, mu={0.0: 0.795, 20.0: 0.77})
    e0 = param_errors(est, TRUTH, 0.0)
    assert e0.a_rel == pytest.approx(0.025) and e0.c_rel == pytest.approx(0.04) and e0.mu_abs == pytest.approx(-0.005)
    assert e0.param_error == pytest.approx(0.04) and e0.success
    e20 = param_errors(est, TRUTH, 20.0)
    assert e20.mu_abs == pytest.approx(0.02) and e20.param_error == pytest.approx(0.04)  # c's 4 % still the largest
    assert not e20.success  # mu off by 0.02 > 0.01
    # each tolerance on its own fails the fit just beyond it
    for field, tol in TOLERANCES.items():
        kw = {"a_rel": 0.0, "c_rel": 0.0, "mu_abs": 0.0}
        kw[field] = tol * 1.01
        assert not ParamErrors(**kw).success
        kw[field] = tol * 0.99
        assert ParamErrors(**kw).success
    with pytest.raises(KeyError, match="no estimate at 10 deg"):
        param_errors(est, TRUTH.__class__(c_mm=0.5, angles=(AngleTruth(10.0, 1.0, 0.5),)), 10.0)


def test_fit_config_is_airr_fits_composition_and_restores_the_callers_hydra():
    from hydra import initialize_config_dir
    from hydra.core.global_hydra import GlobalHydra

    from airr.fit.app import CONF_DIR

    cfg = fit_config(["render.spp=16", "stages.joint.iterations=3"])
    assert cfg.render.spp == 16 and cfg.stages.joint.iterations == 3 and cfg.mtf.kind == "surrogate"
    with pytest.raises(ValueError, match="conf/fit.yaml with overrides"):
        fit_config(["render.nope=1"])
    with initialize_config_dir(config_dir=str(CONF_DIR), version_base="1.3", job_name="outer"):
        outer = GlobalHydra.instance().hydra
        assert synth_config(["seed=3"]).seed == 3
        assert compose("fit", ["render.seed=5"]).render.seed == 5
        assert GlobalHydra.instance().hydra is outer  # the caller's Hydra is back
    assert not GlobalHydra.instance().is_initialized()


def test_setting_overrides_make_the_fit_render_with_the_setting():
    s = ModelSetting(spp=16, k_lobes=3.0, angle_dependent_shift=False)
    ov = setting_overrides(s, 64, "exact")
    cfg = fit_config(ov)
    assert cfg.mtf.kind == "exact" and cfg.render.spp == 16 and cfg.render.resolution == 64
    terms = cfg.model  # airr-fit's model group
    assert terms.k_lobes == 3.0 and terms.angle_dependent_shift is False and terms.effective_area is True
    from airr.fit.problem import requested_model

    assert cfg.model.kind == "rendered" and requested_model(cfg).spp == 16
    an = fit_config(setting_overrides(ModelSetting(kind="analytic", oversample=3), 64, "surrogate"))
    assert an.model.kind == "analytic" and an.model.oversample == 3
    with pytest.raises(ValueError, match=r"^airr.bench.setting_overrides\(\): kind='auto'; allowed: rendered, analytic"):
        setting_overrides(ModelSetting(kind="auto"), 64, "surrogate")


@pytest.fixture(scope="module")
def smoke():
    """airr-fit's smoke experiment: its config and its in-memory dataset (0 and 20 deg)."""
    from airr.fit.data import render_inline_dataset

    cfg = fit_config(["experiment=smoke"])
    return cfg, render_inline_dataset(OmegaConf.to_container(cfg.data.inline, resolve=True))


def test_restrict_angles_keeps_0_and_the_asked_angles(smoke):
    _, data = smoke
    assert restrict_angles(data, []).angles() == [0.0]
    assert restrict_angles(data, [20.0]).angles() == [0.0, 20.0]
    from airr.fit.data import FitDataError

    with pytest.raises(FitDataError, match="no captures at 30 deg; it has 0, 20"):
        restrict_angles(data, [30.0])


@pytest.mark.slow
def test_reduced_fit_is_airr_fits_own_stages(smoke):
    """The reduced fit is airr.fit.fit itself on the captures it keeps."""
    from airr.fit import fit

    cfg, data = smoke
    est = reduced_fit(data, cfg, [20.0])
    assert sorted(est.a) == [0.0, 20.0] and sorted(est.mu) == [0.0, 20.0]
    assert est.resolution == 32 and est.spp == 8 and est.seconds > 0 and est.evaluations > 0
    res = fit(data, cfg)
    assert est.c_mm == res.c_mm and est.c_mm_interval == res.c_mm_interval
    for e in res.angles:
        assert est.a[e.observation_angle_deg] == e.a and est.mu[e.observation_angle_deg] == e.mu
    # a 0-degree-only reduced fit drops the 20-degree captures before the problem is built
    only0 = reduced_fit(data, cfg)
    assert sorted(only0.a) == [0.0] and only0.c_mm == res.c_mm


def _fake_rows():
    rows = []
    for study, xs, key in (("init", [0.5, 1.0, 2.0], "x"), ("spp", [8, 32], "spp"), ("noise", [0.007, 0.03], "noise_rel"),
                           ("c", [0.1, 0.5], "c_over_blur")):
        for x in xs:
            for seed in range(2):
                ok = seed == 0
                r = {"study": study, "x": x, "init_direction": "truth" if (study == "init" and x == 1.0) else
                     ("same" if study == "init" else "default"), "seed": seed, "spp": 32, "noise_rel": 0.007,
                     "c_over_blur": 0.5, "a_rel": 0.01, "c_rel": 0.02 if ok else 0.2, "mu_abs": 0.001, "success": ok}
                r[key] = x
                rows.append(r)
    rows.append({**rows[-1], "a_rel": math.nan, "c_rel": math.nan, "mu_abs": math.nan, "success": False,
                 "note": "fit failed: no edge"})
    return rows


@pytest.mark.slow
def test_plot_fit_stability_writes_a_png_from_rows(tmp_path):
    from airr.bench.charts import _normalised_error, plot_fit_stability

    rows = _fake_rows()
    assert _normalised_error(rows[0]) == pytest.approx(0.4)  # c 2 % of 5 %
    assert _normalised_error(rows[-1]) == math.inf
    path = plot_fit_stability(rows, tmp_path / "f.png", title="t")
    assert path.stat().st_size > 20_000
    # a study that did not run leaves its panel empty rather than failing
    assert plot_fit_stability([r for r in rows if r["study"] == "c"], tmp_path / "g.png").stat().st_size > 10_000


def test_fit_stability_config_refusals():
    from airr.bench.fit_stability import FitStabilityConfig, check_config

    check_config(FitStabilityConfig())
    for kw, msg in ((dict(studies=["bogus"]), "studies=['bogus']"), (dict(init_directions=["up"]), "init_directions"),
                    (dict(seeds=0), "seeds=0"), (dict(spps=[0]), "spps=[0]"), (dict(distances_mm=[50.0]), "two or more")):
        with pytest.raises(ValueError, match=msg.replace("[", r"\[").replace("]", r"\]")):
            check_config(FitStabilityConfig(**kw))


#: A tiny study: 32 px datasets at 32 spp with a 1024-texel source, fits with 2 iterations and
#: a 64-spp control variate (seconds per fit), to check the rows, not the figures.
TINY_SYNTH = ["scene.resolution=32", "texture_resolution=1024"]
TINY_FIT = ["render.resolution=32", "render.spp=8", "render.reference_spp=32", "render.correction_rounds=1",
            "stages.joint.iterations=2", "mtf.noise_realizations=2", "stages.reflectance.margin_mm=1.0",
            "++scene.source_texture_resolution=1024"]


@pytest.mark.slow
def test_fit_stability_rows_share_the_base_fit_and_judge_success_by_the_tolerances():
    from airr.bench.fit_stability import FIT_STABILITY_COLUMNS, FitStabilityConfig, run_fit_stability

    cfg = FitStabilityConfig(enabled=True, seeds=1, studies=["init", "spp", "c"], init_factors=[1.0], spps=[8, 16],
                             c_values_mm=[0.5], distances_mm=[50.0, 250.0], synth_spp=32,
                             synth_overrides=TINY_SYNTH, fit_overrides=TINY_FIT)
    lines = []
    rows = run_fit_stability(cfg, progress=lines.append)
    assert [(r["study"], r["x"]) for r in rows] == [("init", 1.0), ("spp", 8.0), ("spp", 16.0), ("c", 0.5)]
    for r in rows:
        assert set(r) <= set(FIT_STABILITY_COLUMNS)
        assert r["note"] == "" and math.isfinite(r["param_error"]) and r["optim_gradient"] in ("differences", "autograd")
        assert r["success"] == (abs(r["a_rel"]) <= 0.03 and abs(r["c_rel"]) <= 0.05 and abs(r["mu_abs"]) <= 0.01)
        assert r["a_rel"] == pytest.approx(r["a_hat"] / r["a_true"] - 1.0)
    init, spp8, spp16, c = rows
    assert init["a0"] == 1400.0 and init["c0_mm"] == 0.5  # f = 1: started at the truth
    # the base cell (spp 8 is the tiny config's render.spp; the default start) is fitted once, reported twice
    assert spp8["a0"] == pytest.approx(1000.0) and spp8["c0_mm"] == pytest.approx(0.4)
    assert {k: spp8[k] for k in ("a_hat", "c_hat_mm", "mu_hat")} == {k: c[k] for k in ("a_hat", "c_hat_mm", "mu_hat")}
    assert spp16["a_hat"] != spp8["a_hat"]
    assert len(lines) == 3  # three fits for four rows
    assert c["c_over_blur"] == pytest.approx(0.5 / (math.pi * 450.0 / 1400.0))
