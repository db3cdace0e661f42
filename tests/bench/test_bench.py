"""airr-bench: the quick mode end to end (CI), its configs, the sweep's rows, CSV and Pareto front."""
from __future__ import annotations

import math
import os
import re
import subprocess
import sys

import pytest
from hydra import compose, initialize_config_dir
from omegaconf import OmegaConf

import airr
from airr.bench import COLUMNS, PeakRSS, measure_setting, pareto_front, read_csv, write_csv
from airr.bench.app import CONF_DIR, BenchConfig
from airr.model import ModelSetting, measure_references


def _run_app(*overrides: str, cwd) -> subprocess.CompletedProcess:
    env = dict(os.environ)
    env.pop("AIRR_DEBUG", None)
    return subprocess.run([sys.executable, "-m", "airr.bench", *overrides], cwd=cwd, env=env, capture_output=True,
                          text=True, timeout=1200)  # a bound against hangs, not a timing test


@pytest.mark.slow
def test_quick_mode_writes_the_csv_charts_and_the_auto_pick(tmp_path, repo_root):
    out = tmp_path / "b"
    proc = _run_app(f"out={out}", cwd=repo_root)
    assert proc.returncode == 0, proc.stderr
    names = sorted(p.name for p in out.iterdir())
    assert names == ["quick_auto.csv", "quick_command.txt", "quick_sweep.csv", "quick_time_vs_error.png"]
    rows = read_csv(out / "quick_sweep.csv")
    assert list(rows[0]) == list(COLUMNS)
    # analytic + 2 variants x 2 spp, each with both estimators
    assert len(rows) == 2 * 5
    assert {r["mtf_method"] for r in rows} == {"exact", "surrogate"}
    for r in rows:
        assert r["wall_time_s"] > 0 and r["grad_time_s"] > 0 and r["peak_rss_mb"] > 0
        assert 0 <= r["mtf_error"] < 0.5
        assert math.isnan(r["param_error"])  # bench.param_error is off in quick mode: empty, not faked
    # more samples, smaller error (same seed, same scene): the MTF noise falls
    exact = {(r["setting"]): r["mtf_error"] for r in rows if r["mtf_method"] == "exact"}
    assert exact["rendered spp64 K10"] < exact["rendered spp16 K10"]
    auto = read_csv(out / "quick_auto.csv")
    assert auto[0]["picked"] == "analytic os2 K10" and auto[0]["reason"].startswith("Picked 'analytic os2 K10'")
    # the recorded command, with the OMP setting it ran under when there was one
    command = (out / "quick_command.txt").read_text()
    assert re.match(r"(OMP_WAIT_POLICY=\S+ )?python -m airr\.bench out=", command), command
    assert (out / "quick_time_vs_error.png").stat().st_size > 10_000
    # the charts again from the CSVs, nothing measured
    (out / "quick_time_vs_error.png").unlink()
    proc = _run_app(f"out={out}", "charts_only=true", cwd=repo_root)
    assert proc.returncode == 0, proc.stderr
    assert "redrew 1 charts" in proc.stdout and (out / "quick_time_vs_error.png").stat().st_size > 10_000


#: A tiny reduced fit (seconds): airr-fit overrides for bench.param_error.fit_overrides.
TINY_FIT = '["render.reference_spp=64","render.correction_rounds=1","stages.joint.iterations=2","mtf.noise_realizations=4"]'


@pytest.mark.slow
def test_param_error_is_filled_when_requested(tmp_path, repo_root):
    """A tiny reduced fit per fitted setting on data/synthetic fills its rows (surrogate, 0 deg):
    the first variant at 16 spp, and the analytic model."""
    import yaml

    out = tmp_path / "p"
    proc = _run_app(f"out={out}", "bench.resolutions=[64]", "bench.spps=[16]", "bench.param_error.enabled=true",
                    f"bench.param_error.fit_overrides={TINY_FIT}", cwd=repo_root)
    assert proc.returncode == 0, proc.stderr
    fits = {f["setting"]: f for f in read_csv(out / "quick_param_error.csv")}
    expected = {"rendered spp16 K10", "analytic os2 K10"}
    assert set(fits) == expected  # not the second variant, one row each (64 px, surrogate, 0 deg)
    truth = yaml.safe_load((repo_root / "data" / "synthetic" / "ground_truth.yaml").read_text())
    t0 = next(t for t in truth["angles"] if t["observation_angle_deg"] == 0)
    for fit in fits.values():
        assert (fit["resolution"], fit["mtf_method"], fit["observation_angle_deg"]) == (64, "surrogate", 0)
        assert fit["a_true"] == t0["a"] and fit["c_true_mm"] == truth["c_mm"] and fit["mu_true"] == t0["mu"]
        # the CSV keeps 6 significant digits: a_hat to ~4e-6 relative
        assert fit["a_rel"] == pytest.approx(fit["a_hat"] / t0["a"] - 1.0, abs=1e-5)
        assert fit["c_rel"] == pytest.approx(fit["c_hat_mm"] / truth["c_mm"] - 1.0, abs=1e-5)
        assert fit["param_error"] == pytest.approx(max(abs(fit["a_rel"]), abs(fit["c_rel"]), abs(fit["mu_abs"])),
                                                   rel=1e-4)
        assert fit["success"] == (abs(fit["a_rel"]) <= 0.03 and abs(fit["c_rel"]) <= 0.05
                                  and abs(fit["mu_abs"]) <= 0.01)
        assert fit["optim_gradient"] in ("differences", "autograd", "jvp")
    assert "render.spp=16" in fits["rendered spp16 K10"]["fit_overrides"]
    for r in read_csv(out / "quick_sweep.csv"):
        if r["setting"] in fits and r["mtf_method"] == "surrogate":
            assert r["param_error"] == pytest.approx(fits[r["setting"]]["param_error"], rel=1e-5)
        else:  # no fit for it: empty
            assert math.isnan(r["param_error"])
    lines = (out / "quick_command.txt").read_text().splitlines()
    assert lines[1].startswith("# fits measured at commit ") and "optim.gradient=" in lines[1]


def test_charts_only_needs_the_csvs(tmp_path):
    from airr.bench.app import BenchError, run

    with pytest.raises(BenchError, match="charts_only=true needs"):
        run(BenchConfig(out=str(tmp_path), charts_only=True), progress=lambda s: None)


@pytest.mark.parametrize(
    ("override", "message"),
    [
        ("bench.mtf_methods=[fast]", "bench.mtf_methods=['fast']; allowed: a non-empty list of exact, surrogate"),
        ("bench.nope=1", "bad config"),
        ("bench.spps=one", "bad config"),
        ("model.kind=mc", "kind='mc' is unknown"),
    ],
)
def test_bad_input_is_one_line_and_status_2(tmp_path, capsys, override, message):
    from airr.bench.app import main

    with pytest.raises(SystemExit) as exc:
        main([override, f"out={tmp_path / 'x'}"])
    assert exc.value.code == 2
    lines = capsys.readouterr().err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("airr-bench: ") and message in lines[0]
    assert not (tmp_path / "x").exists()


@pytest.mark.parametrize(
    ("overrides", "message"),
    [
        (["bench.param_error.enabled=true", "bench.param_error.variants=some"], "bench.param_error.variants='some'"),
        (["bench.param_error.enabled=true", "bench.param_error.mtf_methods=[iso]"], "bench.param_error.mtf_methods=['iso']"),
        (["bench.param_error.enabled=true", 'bench.param_error.fit_overrides=["render.nope=1"]'],
         "bench.param_error.fit_overrides: airr.bench: conf/fit.yaml with overrides ['render.nope=1']"),
        (["bench=stability", "bench.fit_stability.studies=[bogus]"], "bench.fit_stability: airr.bench.fit_stability: studies=['bogus']"),
        (["bench.sweep=false"], "bench.sweep=false with no study enabled"),
    ],
)
def test_bad_study_input_is_one_line_and_status_2(tmp_path, capsys, overrides, message):
    from airr.bench.app import main

    with pytest.raises(SystemExit) as exc:
        main([*overrides, f"out={tmp_path / 'x'}"])
    assert exc.value.code == 2
    lines = capsys.readouterr().err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("airr-bench: ") and message in lines[0]
    assert not (tmp_path / "x").exists()


@pytest.mark.parametrize("bench", ["quick", "full", "stability"])
@pytest.mark.parametrize("model", ["rendered", "analytic", "auto"])
def test_every_config_composes(bench, model):
    with initialize_config_dir(config_dir=str(CONF_DIR), version_base="1.3", job_name="test"):
        cfg = OmegaConf.to_object(compose(config_name="bench", overrides=[f"bench={bench}", f"model={model}"]))
    assert isinstance(cfg, BenchConfig)
    assert cfg.bench.mode == bench
    from airr.bench.app import model_setting
    from airr.fit.config import ModelConfig

    assert isinstance(cfg.model, ModelConfig) and cfg.model.kind == model
    assert isinstance(model_setting(cfg), ModelSetting)
    model_setting(cfg).validate()
    for case in cfg.bench.scenes:
        airr.SceneConfig(floating_distance_mm=case.floating_distance_mm,
                         observation_angle_deg=case.observation_angle_deg,
                         retroreflector_distance_mm=case.retroreflector_distance_mm).validate()


def test_measure_setting_rows_and_refusals():
    scene = airr.SceneConfig(resolution=32)
    refs = measure_references(scene, 600.0, 0.3, 0.8, setting=ModelSetting(spp=32))
    rows = measure_setting(ModelSetting(spp=8), scene, 600.0, 0.3, 0.8, refs, scene_name="t")
    assert [r["mtf_method"] for r in rows] == ["exact", "surrogate"]
    assert set(rows[0]) == set(COLUMNS)
    with pytest.raises(ValueError, match="measure the reference at the setting's resolution"):
        measure_setting(ModelSetting(spp=8, resolution=48), scene, 600.0, 0.3, 0.8, refs)
    oblique = scene.replace(observation_angle_deg=20.0)
    with pytest.raises(ValueError, match="valid only at observation angle 0"):
        measure_setting(ModelSetting(kind="analytic"), oblique, 600.0, 0.3, 0.8, refs)


def test_pareto_front_known_answer():
    pts = [(1.0, 0.5), (2.0, 0.2), (1.5, 0.6), (3.0, 0.2), (4.0, 0.05), (0.5, math.nan), (2.0, 0.1)]
    assert pareto_front(pts) == [0, 6, 4]
    assert pareto_front([]) == []


def test_csv_round_trip(tmp_path):
    rows = [{"a": 1, "b": 0.25, "c": True, "d": math.nan, "e": "x y"}]
    path = write_csv(tmp_path / "t.csv", rows, ["a", "b", "c", "d", "e"])
    back = read_csv(path)
    assert back[0]["a"] == 1 and back[0]["b"] == 0.25 and back[0]["c"] is True and back[0]["e"] == "x y"
    assert math.isnan(back[0]["d"])


def test_csv_header_from_the_first_row_digits_and_nan_text(tmp_path):
    rows = [{"x": 1.0 / 3.0, "s": "a,b", "n": math.nan, "k": 7}, {"x": 2.5, "s": "", "n": 1e-9, "k": -1}]
    path = write_csv(tmp_path / "sub" / "t.csv", rows, digits=3, nan="nan")  # the folder is made
    assert path.read_text().splitlines() == ["x,s,n,k", '0.333,"a,b",nan,7', "2.5,,1e-09,-1"]
    back = read_csv(path)
    assert back[0]["x"] == 0.333 and math.isnan(back[0]["n"]) and back[1]["k"] == -1


def test_peak_rss_sees_an_allocation():
    with PeakRSS() as mem:
        block = bytearray(64 * 2**20)
        block[::4096] = b"\x01" * len(block[::4096])
        import time

        time.sleep(0.05)
    assert mem.peak_mb - mem.start_mb > 32
    del block
