"""``airr.fit.fit``: the Python API of the fit (FitResult, its uncertainties, bad input)."""
from __future__ import annotations

import json
import math

import numpy as np
import pytest

from airr.fit import AngleResult, FitConfig, FitResult, fit
from airr.fit.data import FitDataError
from tests.fit.conftest import ANALYTIC_FIT, analytic_fit_data, read_results, run_fit



@pytest.fixture(scope="module")
def small():
    """A two-distance analytic dataset for the bad-input tests (they fail before any fit)."""
    return analytic_fit_data(0.01, distances_mm=(50.0, 250.0), with_source=False)


def _cfg(extra: list[str] = ()):
    from airr.bench.fitting import fit_config

    return fit_config([*ANALYTIC_FIT, *extra])


@pytest.fixture(scope="module")
def two_noise_levels():  # about 20 s on a quiet 2-core machine
    """The same truth at two camera noise levels (4x apart), fitted with loss=likelihood."""
    cfg = _cfg(["loss=likelihood"])
    noisy = fit(analytic_fit_data(0.02, seed=1), cfg)
    quiet = fit(analytic_fit_data(0.005, seed=1), cfg)
    return noisy, quiet


@pytest.mark.slow
def test_fit_returns_a_result_with_every_uncertainty(two_noise_levels):
    noisy, _ = two_noise_levels
    assert isinstance(noisy, FitResult) and isinstance(noisy.angles[0], AngleResult)
    lo, hi = noisy.c_mm_interval
    assert lo < hi and noisy.c_mm_stderr > 0  # whether they hold the truth: the next test
    e = noisy.angles[0]
    assert e.a_interval[0] < e.a_interval[1] and e.a_stderr > 0
    assert e.mu_interval[0] < e.mu_interval[1] and e.mu_stderr > 0
    assert e.R_mm == pytest.approx(150.0 + 50.0) and e.a_per_mm == pytest.approx(e.a / e.R_mm)
    d = json.loads(noisy.to_json())
    for key in ("c_mm", "c_mm_stderr", "c_mm_interval", "c_mm_crb", "c_identified", "angles", "losses",
                "loss_history", "timings_s", "curves", "config", "scene", "model", "uncertainty", "notes"):
        assert key in d, key
    assert {"a_stderr", "a_interval", "mu_stderr", "mu_interval", "R_mm", "a_per_mm"} <= set(d["angles"][0])


@pytest.mark.slow
def test_the_truth_lies_in_the_intervals(two_noise_levels):
    """90 % intervals of a fit that sees its own model plus the noise: the truth inside (both levels)."""
    for res in two_noise_levels:
        assert res.c_mm_interval[0] <= 0.5 <= res.c_mm_interval[1], (res.c_mm, res.c_mm_interval)
        a = res.angles[0]
        assert a.a_interval[0] <= 1200.0 <= a.a_interval[1], (a.a, a.a_interval)
        assert a.mu_interval[0] <= 0.8 <= a.mu_interval[1], (a.mu, a.mu_interval)


@pytest.mark.slow
def test_intervals_shrink_as_the_noise_drops(two_noise_levels):
    noisy, quiet = two_noise_levels

    def width(iv):
        return iv[1] - iv[0]

    # 4x less noise: about 4x narrower; asked for at least 2x (the chi^2 scaling and the
    # profile's grid move the ratio a little)
    assert width(quiet.c_mm_interval) < 0.5 * width(noisy.c_mm_interval)
    assert width(quiet.angles[0].a_interval) < 0.5 * width(noisy.angles[0].a_interval)
    assert quiet.angles[0].mu_stderr < 0.5 * noisy.angles[0].mu_stderr
    assert quiet.c_mm_stderr < 0.5 * noisy.c_mm_stderr


@pytest.mark.slow
def test_identification_follows_the_interval_width(two_noise_levels):
    noisy, quiet = two_noise_levels
    for res in (noisy, quiet):
        half = 0.5 * (res.c_mm_interval[1] - res.c_mm_interval[0]) / res.c_mm
        assert res.c_identified == (half <= 0.05), (half, res.c_identified)
        if not res.c_identified:
            assert any(n.startswith("c_mm is not identified") for n in res.notes), res.notes


@pytest.mark.slow
def test_a_dataset_without_source_captures_gives_mu_null_with_the_reason():
    res = fit(analytic_fit_data(0.01, seed=2, distances_mm=(50.0, 250.0), with_source=False), _cfg())
    e = res.angles[0]
    assert e.mu is None and e.mu_interval is None and e.mu_stderr is None
    assert "no source capture" in e.mu_reason and "Eq. 8" in e.mu_reason
    assert "no source capture at 0 deg" in res.mu_reason
    assert math.isfinite(res.c_mm) and e.a > 0
    d = res.to_dict()
    assert d["angles"][0]["mu"] is None and d["losses"]["stage3"]["0"] is None


def test_no_zero_degree_captures_is_one_line(small):
    import copy

    data = copy.deepcopy(small)
    for o in data.observations:
        o.observation_angle_deg = 10.0
    with pytest.raises(FitDataError) as err:
        fit(data, _cfg())
    msg = str(err.value)
    assert msg.startswith("airr.fit.fit(): ") and "no 0-degree" in msg and "\n" not in msg


@pytest.mark.parametrize("field, value", [("a", -1000.0), ("c_mm", 0.0), ("mu", float("nan"))])
def test_a_non_positive_initial_guess_is_one_line(small, field, value):
    cfg = _cfg()
    cfg.retroreflector[field] = value
    with pytest.raises(FitDataError) as err:
        fit(small, cfg)
    msg = str(err.value)
    assert msg.startswith("airr.fit.fit(): ") and f"retroreflector.{field}=" in msg and "> 0" in msg


def test_an_unknown_config_field_is_one_line(small):
    with pytest.raises(FitDataError) as err:
        fit(small, {"fit": {"los": "paper"}})
    msg = str(err.value)
    assert msg.startswith("airr.fit.fit(): config: ") and "los" in msg and "\n" not in msg


def test_an_unknown_loss_is_one_line(small):
    with pytest.raises(FitDataError, match=r"^airr\.fit\.fit\(\): fit\.loss='chi' is unknown; allowed: 'paper', 'likelihood'"):
        fit(small, _cfg(["fit.loss=chi"]))


@pytest.mark.parametrize("override, message", [
    ("render.correction_rounds=-1", r"render\.correction_rounds=-1 must be an integer >= 0"),
    ("render.correction_tol=0", r"render\.correction_tol=0\.0 must be a finite number > 0"),
])
def test_bad_correction_rounds_are_one_line(small, override, message):
    with pytest.raises(FitDataError, match=rf"^airr\.fit\.fit\(\): {message}"):
        fit(small, _cfg([override]))


@pytest.mark.slow
def test_a_fit_config_dataclass_is_accepted():
    from omegaconf import OmegaConf

    cfg = OmegaConf.to_object(_cfg())
    assert isinstance(cfg, FitConfig)
    res = fit(analytic_fit_data(0.01, seed=3, distances_mm=(50.0, 250.0), with_source=False), cfg)
    assert res.config["model"]["kind"] == "analytic"


#: The inline dataset of the airr-fit comparison: 0 degrees only, so every render is analytic.
INLINE = [
    "experiment=smoke",
    *ANALYTIC_FIT,
    "data.inline.observation_angles_deg=[0.0]",
    "data.inline.floating_distances_mm=[50.0,150.0,250.0]",
    "data.inline.a=[1200.0]",
    "data.inline.mu=[0.8]",
]


@pytest.mark.slow
def test_fit_equals_airr_fits_results_json(tmp_path):
    from omegaconf import OmegaConf

    from airr.bench.fitting import fit_config
    from airr.fit.data import render_inline_dataset

    out = tmp_path / "run"
    proc = run_fit([*INLINE, f"hydra.run.dir={out}", "resume=false"], tmp_path)
    assert proc.returncode == 0, proc.stderr[-3000:]
    app = read_results(out)
    cfg = fit_config([*INLINE, "resume=false"])
    res = fit(render_inline_dataset(OmegaConf.to_container(cfg.data.inline, resolve=True)), cfg).to_dict()
    for d in (app, res):
        d.pop("timings_s")
    assert app.keys() == res.keys()
    for key in app:
        if key == "config":
            continue  # the app's has the run folder's hydra keys resolved the same; compared below
        assert res[key] == app[key], key
    assert res["config"]["fit"] == app["config"]["fit"] and res["config"]["model"] == app["config"]["model"]


def test_the_fit_runs_on_its_torch_threads_and_gives_the_callers_back(small, monkeypatch):
    import torch

    import airr.fit.core as core

    seen = []

    def fake_fit(*args):
        seen.append(torch.get_num_threads())
        raise FitDataError("airr.fit.fit(): stop here")

    before = torch.get_num_threads()
    torch.set_num_threads(2)
    try:
        monkeypatch.setattr(core, "_fit", fake_fit)
        with pytest.raises(FitDataError, match=r"^airr\.fit\.fit\(\): stop here$"):
            fit(small)
        assert seen == [core.FIT_TORCH_THREADS]
        assert torch.get_num_threads() == 2  # restored after an error too
    finally:
        torch.set_num_threads(before)
