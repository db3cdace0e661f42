"""airr-plan (airr.plan): the bound of a capture plan and the best added capture."""
from __future__ import annotations

import json
import math
import sys

import numpy as np

import pytest

from airr.plan import PlanConfig, PlanError, check_plan, main, plan_captures, report

# 32 px of 0.2 mm, one cell per pixel: the small configuration of tests/fit/test_information.py
SMALL = ["scene.resolution=32", "scene.image_size_mm=6.4", "oversample=1"]


def _compose(repo_root, overrides):
    from hydra import compose, initialize_config_dir
    from omegaconf import OmegaConf

    with initialize_config_dir(config_dir=str(repo_root / "conf"), version_base="1.3"):
        return OmegaConf.to_object(compose(config_name="plan", overrides=overrides))


def test_config_composes_to_the_schema(repo_root):
    cfg = _compose(repo_root, [])
    assert isinstance(cfg, PlanConfig)
    check_plan(cfg)
    synth = _compose_synth(repo_root)
    assert cfg.scene == synth.scene and cfg.noise == synth.noise  # plans what airr-synth renders
    assert cfg.distances_mm == synth.distances_mm


def _compose_synth(repo_root):
    from hydra import compose, initialize_config_dir
    from omegaconf import OmegaConf

    import airr.synth  # noqa: F401 (registers synth_schema)

    with initialize_config_dir(config_dir=str(repo_root / "conf"), version_base="1.3"):
        return OmegaConf.to_object(compose(config_name="synth"))


@pytest.mark.slow
def test_plan_ranks_candidates_and_writes_json(repo_root, tmp_path, capsys):
    from airr.plan import run

    cfg = _compose(repo_root, [*SMALL, "distances_mm=[50,250]", "candidates_mm=[150]", "exposure_factor=4",
                               f"out={tmp_path / 'plan.json'}", "angles_deg=[0,30]"])
    res = run(cfg)
    text = capsys.readouterr().out
    kinds = sorted((c.kind, c.floating_distance_mm) for c in res.candidates)
    assert kinds == [("distance", 150.0), ("exposure", 50.0), ("exposure", 250.0)]
    sig = [c.sigma["c_mm"] for c in res.candidates]
    assert sig == sorted(sig) and all(s < res.bound.sigma["c_mm"] for s in sig)
    assert all(c.sigma_c_change < 0 for c in res.candidates)
    assert f"best: {res.best.label}" in text
    assert "angles 30 deg are not in the bound" in text
    assert "c_mm  sigma" in text and "%" in text
    doc = json.loads((tmp_path / "plan.json").read_text())
    assert doc["best"] == res.best.label
    assert doc["sigma"]["c_mm"] == pytest.approx(res.bound.sigma["c_mm"])
    # an exposure candidate equals a plan with that exposure
    from airr.fit.information import cramer_rao_plan

    exp50 = next(c for c in res.candidates if c.kind == "exposure" and c.floating_distance_mm == 50.0)
    direct = cramer_rao_plan(cfg.scene, [50.0, 250.0], 1400.0, 0.5, 0.85, noise=cfg.noise, exposures=[4.0, 1.0],
                             oversample=1)
    assert exp50.sigma["c_mm"] == pytest.approx(direct.sigma["c_mm"], rel=1e-9)
    assert report(cfg, res).splitlines()[0].startswith("airr-plan: Cramer-Rao bound at a=1400")


BAD = [
    (["angles_deg=[15,30]"], r"^airr-plan: angles_deg=\[15\.0, 30\.0\] has no 0-degree capture; allowed: a list that includes 0"),
    (["c_mm=-0.5"], r"^airr-plan: c_mm=-0\.5 must be a finite number > 0 \(mm\)$"),
    (["a=0"], r"^airr-plan: a=0\.0 must be a finite number > 0 \(1/rad\)$"),
    (["mu=1.5"], r"^airr-plan: mu=1\.5 must be a finite number > 0 and <= 1$"),
    (["distances_mm=[]"], r"^airr-plan: distances_mm=\[\] is empty"),
    (["candidates_mm=[0]"], r"^airr-plan: candidates_mm\[0\]=0\.0 must be a finite number > 0 \(mm\)$"),
    (["exposures=[1,2]"], r"^airr-plan: exposures=\[1\.0, 2\.0\] has 2 entries; allowed: one per distance \(5\)"),
    (["sigma_c=1"], r"^airr-plan: bad config: Could not override 'sigma_c'.*Key 'sigma_c' not in 'PlanConfig'"),
    (["scene.resoluton=32"], r"^airr-plan: bad config: .*Key 'resoluton' not in 'SceneConfig'"),
]


@pytest.mark.parametrize("args, pattern", BAD, ids=[b[0][0].split("=")[0] for b in BAD])
def test_bad_input_is_one_line_exit_2(repo_root, monkeypatch, capfd, args, pattern):
    import re

    monkeypatch.chdir(repo_root)
    monkeypatch.setattr(sys, "argv", ["airr-plan"])
    with pytest.raises(SystemExit) as info:
        main(args)
    assert info.value.code == 2
    out, err = capfd.readouterr()
    lines = err.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in err + out, err
    assert re.search(pattern, lines[0]), lines[0]


def test_plan_error_from_the_function():
    with pytest.raises(PlanError, match=r"^airr-plan: exposure_factor=-1 must be a finite number > 0$"):
        plan_captures(PlanConfig(exposure_factor=-1))


@pytest.mark.slow
def test_added_distance_and_exposure_lower_sigma_c_as_the_spread_of_fits_does(repo_root):
    # The plan's predictions for one small configuration (one capture at L = 250 mm, 32 px)
    # against the spread of 30 weighted-least-squares fits per plan (tests/helpers.py:
    # airr-synth's camera, reduced-model fits). Predicted: 4x the photons halves sigma_c
    # (shot-limited), a capture at 50 mm cuts it to ~0.4. The sample std of 30 draws has a
    # relative standard error of 13 %, a ratio of two of them ~19 %: the observed ratio must
    # lie within 0.6..1.6 of the predicted one and below 0.8 (a clear decrease).
    from airr.data.synth import NoiseConfig
    from tests.helpers import wls_fit_spread

    cfg = _compose(repo_root, [*SMALL, "distances_mm=[250]", "candidates_mm=[50]", "exposure_factor=4"])
    res = plan_captures(cfg)
    by = {c.kind: c for c in res.candidates}
    truth = {"a": cfg.a, "c_mm": cfg.c_mm, "mu": cfg.mu}
    noise = NoiseConfig()
    base = wls_fit_spread(cfg.scene, [250.0], [1.0], noise, truth, n_fits=30, seed=11)
    assert base["bound"].sigma["c_mm"] == pytest.approx(res.bound.sigma["c_mm"], rel=1e-9)
    more = wls_fit_spread(cfg.scene, [250.0], [4.0], noise, truth, n_fits=30, seed=12)
    added = wls_fit_spread(cfg.scene, [250.0, 50.0], [1.0, 1.0], noise, truth, n_fits=30, seed=13)
    names = ("a", "c_mm", "mu")
    for run_ in (base, more, added):  # unbiased at the truth: a broken exposure would shift mu
        bias = run_["estimates"].mean(axis=0) - np.array([truth[n] for n in names])
        for i, n in enumerate(names):
            assert abs(bias[i]) < 4 * run_["bound"].sigma[n] / math.sqrt(30), (n, bias[i])
    for run_, cand in ((more, by["exposure"]), (added, by["distance"])):
        predicted = cand.sigma["c_mm"] / res.bound.sigma["c_mm"]
        observed = run_["std"]["c_mm"] / base["std"]["c_mm"]
        assert observed < 0.8, (cand.label, observed)
        assert 0.6 < observed / predicted < 1.6, (cand.label, observed, predicted)
