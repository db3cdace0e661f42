"""The coverage study (airr.bench.coverage): one shrunken job end to end, and the summary's
maths on hand-made rows."""
from __future__ import annotations

import math
import os
import subprocess
import sys

import pytest

from airr.bench.coverage import (
    NOT_REPORTED,
    ROW_COLUMNS,
    CoverageTruth,
    acceptance,
    plot_coverage,
    read_rows,
    row_from_results,
    summarize_coverage,
    write_summary,
)


class _Bound:
    sigma = {"a": 10.0, "c_mm": 0.02, "mu": 0.001}


TRUTH = CoverageTruth(c_mm=0.5, a=1400.0, mu=0.85, a_oblique=1160.0, mu_oblique=0.77)


def test_row_from_results_reads_reported_fields():
    results = {
        "c_mm": 0.53, "c_mm_stderr": 0.01, "c_mm_interval": [0.51, 0.55], "c_mm_crb": 0.019, "c_identified": True,
        "angles": [
            {"observation_angle_deg": 0.0, "a": 1390.0, "mu": 0.851, "a_stderr": 5.0, "a_interval": [1380.0, 1400.0],
             "mu_stderr": 0.001, "mu_interval": [0.849, 0.853]},
            {"observation_angle_deg": 30.0, "a": 1170.0, "mu": 0.77, "a_interval": [1165.0, 1175.0]},
        ],
    }
    row = row_from_results(results, TRUTH, _Bound(), 30.0)
    assert row["c_err_mm"] == pytest.approx(0.03) and row["c_rel_err"] == pytest.approx(0.06)
    assert row["c_covered"] is False and row["c_identified"] is True  # claims c, misses it
    assert row["c_err_over_crb"] == pytest.approx(1.5) and row["c_crb_fit_mm"] == 0.019
    assert row["a_covered"] is True and row["a_err"] == pytest.approx(-10.0) and row["a_err_over_crb"] == pytest.approx(-1.0)
    assert row["mu_covered"] is True
    assert row["a_oblique_err"] == pytest.approx(10.0) and row["a_oblique_covered"] is False
    assert row["note"] == ""
    assert set(row) <= set(ROW_COLUMNS)


def test_row_from_results_leaves_unreported_fields_empty():
    # today's results.json: estimates only
    results = {"c_mm": 0.45, "angles": [{"observation_angle_deg": 0.0, "a": 1410.0, "mu": 0.85},
                                        {"observation_angle_deg": 30.0, "a": 1160.0, "mu": 0.77}]}
    row = row_from_results(results, TRUTH, _Bound(), 30.0)
    for k in ("c_stderr_mm", "c_lo_mm", "c_hi_mm", "c_covered", "c_identified", "c_crb_fit_mm", "a_covered",
              "mu_covered", "a_oblique_covered"):
        assert row[k] is None, k
    assert row["c_err_mm"] == pytest.approx(-0.05) and row["c_crb_mm"] == 0.02  # the bound is ours, always there
    assert NOT_REPORTED in row["note"] and "c_mm_interval" in row["note"] and "c_identified" in row["note"]


def _row(truth, seed, err, lo=None, hi=None, ident=None, crb=0.02, c=0.5, ratio=0.5):
    cov = None if lo is None else bool(c + lo <= c <= c + hi)
    return {"truth": truth, "seed": seed, "c_true_mm": c, "c_over_blur": ratio, "c_err_mm": err, "c_crb_mm": crb,
            "c_lo_mm": None if lo is None else c + lo, "c_hi_mm": None if hi is None else c + hi, "c_covered": cov,
            "c_identified": ident, "a_err": 1.0, "a_crb": 2.0, "mu_err": None, "mu_crb": 0.001}


def test_summary_maths_on_hand_made_rows():
    rows = [
        _row(0, 0, 0.01, -0.02, 0.02, True),    # covered
        _row(0, 1, 0.03, 0.01, 0.05, True),     # covered (interval shifted)
        _row(0, 2, -0.04, -0.01, 0.01, True),   # missed, identified
        _row(0, 3, 0.00, -0.03, 0.03, False),   # covered, not identified
        _row(1, 0, 0.2, None, None, None, crb=0.1, c=0.1, ratio=0.1),   # no interval reported
        _row(1, 1, -0.1, None, None, None, crb=0.1, c=0.1, ratio=0.1),
    ]
    s = {(r["group"], r["parameter"]): r for r in summarize_coverage(rows)}
    c0 = s[("truth 0", "c_mm")]
    errs = [0.01, 0.03, -0.04, 0.0]
    mean = sum(errs) / 4
    sd = math.sqrt(sum((e - mean) ** 2 for e in errs) / 3)
    assert c0["n"] == 4 and c0["bias"] == pytest.approx(mean) and c0["bias_stderr"] == pytest.approx(sd / 2)
    rms = math.sqrt(sum(e * e for e in errs) / 4)
    assert c0["rms_error"] == pytest.approx(rms) and c0["rms_over_crb"] == pytest.approx(rms / 0.02)
    assert c0["n_interval"] == 4 and c0["coverage"] == pytest.approx(0.75)
    assert c0["coverage_stderr"] == pytest.approx(math.sqrt(0.75 * 0.25 / 4))
    assert c0["n_identified"] == 3 and c0["identified_outside"] == pytest.approx(1 / 3)
    assert c0["c_over_blur"] == 0.5 and c0["note"] == ""
    c1 = s[("truth 1", "c_mm")]
    assert c1["n_interval"] == 0 and "coverage" not in c1 and "identified_outside" not in c1
    assert f"intervals: {NOT_REPORTED}" in c1["note"] and f"c_identified: {NOT_REPORTED}" in c1["note"]
    assert c1["bias"] == pytest.approx(0.05) and c1["rms_over_crb"] == pytest.approx(math.sqrt(0.025) / 0.1)
    allc = s[("all", "c_mm")]
    assert allc["n"] == 6 and allc["n_interval"] == 4 and allc["crb"] == pytest.approx((4 * 0.02 + 2 * 0.1) / 6)
    assert s[("all", "mu")]["n"] == 0 and "bias" not in s[("all", "mu")]  # nothing measured: no number
    assert s[("truth 0", "a")]["rms_over_crb"] == pytest.approx(0.5)


def _fit_row(truth, seed, c_err=0.0, a_err=0.0, ident=True, covered=True, crb=0.01, se=0.02, arm="defaults"):
    """A row of a fit of c 0.5 mm, a 1000 /rad: relative errors, one covered flag for all."""
    return {"truth": truth, "seed": seed, "arm": arm, "c_true_mm": 0.5, "c_hat_mm": 0.5 * (1 + c_err),
            "c_err_mm": 0.5 * c_err, "c_rel_err": c_err, "c_stderr_mm": 0.5 * se, "c_crb_mm": 0.5 * crb,
            "c_covered": covered, "c_identified": ident, "a_true": 1000.0, "a_hat": 1000.0 * (1 + a_err),
            "a_err": 1000.0 * a_err, "a_stderr": 1000.0 * se, "a_covered": covered, "mu_err": 0.0,
            "mu_covered": True, "a_oblique_true": 800.0, "a_oblique_hat": 800.0, "a_oblique_err": 0.0,
            "a_oblique_covered": True}


def test_acceptance_figures_meet_and_fail_where_they_should():
    good = [_fit_row(t, s, c_err=0.004 * (s - 1), a_err=0.002 * (s - 1)) for t in range(2) for s in range(3)]
    # two misses in 24 pairs: 92 % held, inside 80-97 %
    good[0]["a_oblique_covered"] = good[1]["mu_covered"] = False
    met = {a["criterion"]: a for a in acceptance(good)}
    assert all(a["met"] is True for a in met.values()), met
    assert met["90 % intervals hold the truth"]["measured"] == "22 of 24 (92 %)"

    every = acceptance([dict(r, a_oblique_covered=True, mu_covered=True) for r in good])
    assert next(a for a in every if a["criterion"].startswith("90 %"))["met"] is False  # 100 %: too wide
    bad = [dict(r) for r in good]
    bad[0].update(c_err_mm=0.5 * 0.08, c_rel_err=0.08, c_covered=False)   # identified, 8 % off, outside
    bad[3].update(a_err=1000.0 * 0.05)                                     # truth 1 seed 0: a 5 % off
    for r in bad[3:]:
        r.update(c_err_mm=0.5 * 0.015, c_rel_err=0.015)                    # truth 1: c +1.5 %, sigma 2 %
    bad[5]["a_hat"] = 19900.0                                             # within 1 % of a's bound
    got = {a["criterion"]: a for a in acceptance(bad)}
    assert got["identified fits recover the truth (a 3 %, c 5 %, mu 0.01)"]["measured"] == "4 of 6 (67 %)"
    assert got["fits that claim c identified with the truth outside"]["measured"] == "1 of 6 (17 %)"
    assert got["per truth, mean c_mm error within 0.5 stated sigma"]["met"] is False
    assert "truth 1: +0.75 sigma" in got["per truth, mean c_mm error within 0.5 stated sigma"]["measured"]
    assert got["per truth, mean a error within 0.5 stated sigma"]["met"] is False
    assert got["RMS(c) <= 2 x CRB where the CRB is under 5 %"]["measured"].startswith("1 of 2 truths (truth 0: 4.62x")
    near = got["estimates within 1 % of a default bound (each needs the fit's flag)"]
    assert near["met"] is None and "truth 1 seed 2 a_hat=19900" in near["measured"]
    assert all(got[k]["met"] is False for k in got if k.startswith(("identified", "fits that", "RMS")))
    one_seed = acceptance(good[:1])
    assert next(a for a in one_seed if "stated sigma" in a["criterion"])["met"] is None  # one seed: cannot tell


def test_arms_are_summarised_apart():
    rows = [dict(_row(0, k, 0.01, -0.02, 0.02, True), arm="defaults") for k in range(2)]
    rows += [dict(_row(0, k, 0.05, 0.04, 0.06, True), arm="analytic") for k in range(2)]
    s = {(r["group"], r["parameter"]): r for r in summarize_coverage(rows)}
    assert s[("defaults truth 0", "c_mm")]["bias"] == pytest.approx(0.01)
    assert s[("analytic all", "c_mm")]["bias"] == pytest.approx(0.05) and s[("analytic all", "c_mm")]["coverage"] == 0.0
    assert ("truth 0", "c_mm") not in s  # two arms: every group names its arm


def test_a_truth_can_have_its_own_oblique_angle():
    from airr.bench.coverage import CoverageConfig, check_coverage

    cfg = CoverageConfig(truths=[CoverageTruth(oblique_deg=15.0), CoverageTruth(oblique_deg=50.0)])
    with pytest.raises(ValueError, match=r"truths\[1\]\.oblique_deg=50\.0 out of range"):
        check_coverage(cfg)
    with pytest.raises(ValueError, match="arms has the main arm's name 'main'"):
        check_coverage(CoverageConfig(arms={"main": ["model=analytic"]}))


def test_summary_files_from_rows(tmp_path):
    from airr.bench.charts import write_csv
    from airr.bench.coverage import _cells

    rows = [dict(_row(0, k, 0.01 * (k - 1), -0.02, 0.02, k != 2), a_true=1400.0, mu_true=0.85) for k in range(3)]
    for k, r in enumerate(rows):
        write_csv(tmp_path / "coverage_rows" / f"t0_s{k}.csv", [_cells(r)], ROW_COLUMNS)
    back = read_rows(tmp_path / "coverage_rows")
    assert back[0]["c_identified"] is True and back[0]["mu_err"] is None and back[0]["c_err_mm"] == pytest.approx(-0.01)
    files = write_summary(tmp_path, progress=lambda s: None)
    assert sorted(files) == ["coverage_acceptance_csv", "coverage_png", "coverage_rows_csv", "coverage_summary_csv"]
    assert (tmp_path / "coverage_acceptance.csv").read_text().startswith("arm,criterion,measured,target,met,n")
    assert (tmp_path / "coverage.png").stat().st_size > 5_000
    text = (tmp_path / "coverage_summary.csv").read_text().splitlines()
    assert text[0].startswith("group,c_over_blur,parameter,n,bias")
    with pytest.raises(ValueError, match=r"^airr\.bench\.coverage: no rows in"):
        write_summary(tmp_path / "empty")
    assert plot_coverage([], tmp_path / "empty.png").is_file()


def _bench(*args, cwd, timeout=600):
    env = dict(os.environ)
    env.pop("AIRR_DEBUG", None)
    env["PYTHONPATH"] = str(cwd) + os.pathsep + env.get("PYTHONPATH", "")
    return subprocess.run([sys.executable, "-m", "airr.bench", *args], cwd=cwd, env=env, capture_output=True,
                          text=True, timeout=timeout)


#: A shrunken study: 1 truth, 1 seed, 32 px captures (the fit measures its camera noise 2 mm from the edge), 2 distances at 0 deg only, a tiny fit.
SHRUNKEN = [
    "bench.coverage.truth=0", "bench.coverage.seed=0",
    "bench.coverage.truths=[{c_mm:0.5,a:1400,mu:0.85,a_oblique:1160,mu_oblique:0.77}]",
    "bench.coverage.distances_mm=[50,250]", "bench.coverage.oblique_deg=0", "bench.coverage.synth_spp=4",
    'bench.coverage.synth_overrides=["scene.resolution=32","scene.image_size_mm=6.4","texture_resolution=256",'
    '"noise.bits=12"]',
    'bench.coverage.fit_overrides=["plots=false","progress=false","render.resolution=32","render.spp=4",'
    '"render.reference_spp=8","render.source_spp=4","render.correction_rounds=1","stages.joint.iterations=2",'
    '"stages.reflectance.max_iterations=2","stages.reflectance.margin_mm=0.5","mtf.noise_realizations=2"]',
]


@pytest.mark.slow
def test_shrunken_study_runs_and_summarises(tmp_path, repo_root):
    out = tmp_path / "cov"
    proc = _bench("bench=coverage", f"out={out}", *SHRUNKEN, cwd=repo_root)
    assert proc.returncode == 0, proc.stderr[-3000:]
    rows = read_rows(out / "coverage_rows")
    assert len(rows) == 1  # the command-line values replace the config's sweep
    r = rows[0]
    assert r["truth"] == 0 and r["seed"] == 0 and r["resolution"] == 32
    assert r["c_hat_mm"] is not None and r["c_err_mm"] == pytest.approx(r["c_hat_mm"] - 0.5, rel=1e-4)  # CSV: 6 digits
    assert r["c_crb_mm"] > 0 and r["noise_origin"] == "manifest"
    assert r["c_over_blur"] == pytest.approx(0.5 * 1400 / (math.pi * 450.0), rel=1e-4)
    assert r["fit_command"].startswith("python -m airr.fit data.root=")
    proc = _bench("bench=coverage_summary", f"out={out}", cwd=repo_root)
    assert proc.returncode == 0, proc.stderr[-3000:]
    assert (out / "coverage.png").is_file() and (out / "coverage_summary.csv").is_file()
    assert "coverage all c_mm: n 1" in proc.stdout


def test_configs_compose(repo_root):
    from hydra import compose, initialize_config_dir
    from omegaconf import OmegaConf

    import airr.fit.config  # noqa: F401 (registers model/model_schema, which conf/model uses)
    from airr.bench.app import CONF_DIR, BenchConfig, _check

    with initialize_config_dir(config_dir=str(CONF_DIR), version_base="1.3"):
        cfg = compose(config_name="bench", overrides=["bench=coverage"], return_hydra_config=True)
        assert str(cfg.hydra.mode) in ("MULTIRUN", "RunMode.MULTIRUN")
        assert cfg.hydra.sweeper.params["bench.coverage.truth"] == "0,1,2,3,4,5"
        assert cfg.hydra.sweeper.params["bench.coverage.seed"] == "0,1,2"
        obj = OmegaConf.to_object(compose(config_name="bench", overrides=["bench=coverage"]))
        defaults = OmegaConf.to_object(compose(config_name="bench", overrides=["bench=coverage_defaults"]))
        summ = OmegaConf.to_object(compose(config_name="bench", overrides=["bench=coverage_summary"]))
    assert isinstance(obj, BenchConfig)
    _check(obj)
    _check(summ)
    cov = obj.bench.coverage
    assert cov.enabled and not obj.bench.sweep and summ.bench.coverage.summary
    ratios = [t.c_mm * t.a / (math.pi * (400.0 + min(cov.distances_mm))) for t in cov.truths]
    assert len(ratios) >= 6 and min(ratios) == pytest.approx(0.1, abs=0.01) and max(ratios) == pytest.approx(1.2, abs=0.01)
    # the study of what users run: airr-synth and airr-fit as typed, the analytic model a second arm
    d = defaults.bench.coverage
    _check(defaults)
    assert d.synth_overrides == [] and d.synth_spp == 256 and d.distances_mm == [50.0, 100.0, 150.0, 200.0, 250.0]
    assert d.fit_overrides == ["plots=false", "progress=false"] and d.arms == {"analytic": ["model=analytic"]}
    assert len(d.truths) >= 8 and min(t.a for t in d.truths) <= 500 and max(t.a for t in d.truths) >= 2500
    assert min(t.a_oblique for t in d.truths) < 600 and {t.oblique_deg for t in d.truths} - {30.0}
    assert min(t.mu for t in d.truths) <= 0.5 and max(t.mu for t in d.truths) >= 0.9
    r = [t.c_mm * t.a / (math.pi * 450.0) for t in d.truths]
    assert min(r) == pytest.approx(0.1, abs=0.01) and max(r) == pytest.approx(1.2, abs=0.01)


def test_bad_coverage_config_is_one_line(repo_root, monkeypatch, capfd):
    from airr.bench.app import main

    monkeypatch.chdir(repo_root)
    monkeypatch.setattr(sys, "argv", ["airr-bench"])
    with pytest.raises(SystemExit) as info:
        main(["bench=coverage_summary", "bench.coverage.distances_mm=[50]"])
    assert info.value.code == 2
    err = capfd.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("airr-bench: airr.bench.coverage: distances_mm=[50.0]; allowed: two or more")
