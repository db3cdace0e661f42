"""The 8-bit sRGB JPEG path of airr-ingest agrees with the 16-bit linear path on a render, and
the chart chain through the fit: each capture's own source pattern."""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest


def test_capture_source_shows_the_crop_airr_ingest_cut():
    """chart_source placed at a capture's centre (and turned as airr-ingest turns a
    horizontal edge's crop, numpy.rot90) shows around the display centre exactly what the
    unplaced chart shows around that point: the fit's render of it is the capture's view."""
    from airr.bench.jpeg_chain import chart_source

    n, display = 1200, 120.0  # 0.1 mm texels; centres on texel corners so the windows align
    full = chart_source(n, display).numpy()
    half = 40  # a 8 mm window

    def window(img: np.ndarray, x_mm: float, y_mm: float) -> np.ndarray:
        col = int(round((x_mm + display / 2) / (display / n)))
        row = int(round((display / 2 - y_mm) / (display / n)))
        return img[row - half : row + half, col - half : col + half]

    for centre, turned in (((5.0, 0.5), False), ((-0.5, 5.0), True), ((0.0, -5.0), True)):
        placed = chart_source(n, display, centre_mm=centre, turned=turned).numpy()
        want = window(full, *centre)
        want = np.rot90(want) if turned else want
        got = window(placed, 0.0, 0.0)
        assert np.ptp(want) > 0.5  # an edge of the square is inside the window
        np.testing.assert_allclose(got, want, atol=0.02)  # the texture's 0.5-texel blur


@pytest.mark.slow
def test_jpeg_path_matches_16bit_within_uncertainty(tmp_path: Path):
    from airr.bench.jpeg_chain import run

    r = run(spp=16, resolution=400, out=tmp_path)
    a, b = r["linear16"], r["srgb8"]
    assert len(a["edges"]) == len(b["edges"]) == 4
    # the same render: JPEG compression and 8-bit codes (with the exact sRGB curve) must move
    # the mean MTF by less than the capture's own reported uncertainty (edge spread)
    assert abs(r["diff"]) <= r["err"], r
    assert 0.3 < a["mean_mtf"] < 0.9


@pytest.mark.slow
def test_jpeg_and_16bit_fits_agree(tmp_path: Path):
    """The chain through the fit, each capture rendered with its own chart pattern: the JPEG
    dataset's a and c_mm are the 16-bit one's. Shrunk (400 px, 16 spp renders; the fit's
    samples and steps cut), so the truth is checked loosely (the full settings' figures are
    in docs/real-captures.md) and the two encodings against their combined errors."""
    from airr.bench.jpeg_chain import TRUTH, run_fit

    r = run_fit(spp=16, resolution=400, out=tmp_path, quick=True)
    assert r["own_pattern"]
    a, b = r["linear16"], r["srgb8"]
    for res in (a, b):
        assert res.angles[0].a == pytest.approx(TRUTH["a"], rel=0.10)
        assert res.c_mm == pytest.approx(TRUTH["c_mm"], rel=0.25)
        # the truth within 3.5 stated standard errors (shrunk settings: looser than the 90 % interval)
        assert abs(res.c_mm - TRUTH["c_mm"]) <= 3.5 * res.c_mm_stderr, (res.c_mm, res.c_mm_stderr)
        assert abs(res.angles[0].a - TRUTH["a"]) <= 3.5 * res.angles[0].a_stderr, res.angles[0]
        assert res.angles[0].mu is not None or res.angles[0].mu_reason  # mu or why not
    sa = math.hypot(a.angles[0].a_stderr, b.angles[0].a_stderr)
    sc = math.hypot(a.c_mm_stderr, b.c_mm_stderr)
    assert abs(a.angles[0].a - b.angles[0].a) <= 3 * sa
    assert abs(a.c_mm - b.c_mm) <= 3 * sc


def test_fit_rows_and_summary_judge_the_intervals_against_the_truth(capsys: pytest.CaptureFixture):
    """The rows the bench writes (--csv) put the truth inside or outside each interval as the
    numbers say, and the several-seed summary counts them and states RMS error against sigma."""
    from types import SimpleNamespace

    from airr.bench.jpeg_chain import FIT_COLUMNS, TRUTH, _print_fit, _print_summary, fit_rows

    def result(a, a_iv, c, c_iv):
        angle = SimpleNamespace(a=a, a_interval=a_iv, a_per_mm=a / 200.0, R_mm=200.0, a_stderr=10.0)
        return SimpleNamespace(angles=[angle], c_mm=c, c_mm_interval=c_iv, c_identified=True, c_mm_stderr=0.005,
                               uncertainty={"stage1": {"chi2": 12.0, "dof": 58}})

    ta, tc = TRUTH["a"], TRUTH["c_mm"]
    r = {"truth": dict(TRUTH), "seed": 7, "seconds": 1.0, "distances_mm": [50.0], "chart_mm": 24.0,
         "square_mm": 10.0, "own_pattern": True,
         "linear16": result(1.01 * ta, (0.99 * ta, 1.03 * ta), 0.98 * tc, (0.985 * tc, 0.995 * tc)),
         "srgb8": result(0.99 * ta, (0.98 * ta, 1.0 * ta), 1.0 * tc, (0.99 * tc, 1.01 * tc))}
    rows = fit_rows(r)
    assert [x["encoding"] for x in rows] == ["linear16", "srgb8"] and set(rows[0]) == set(FIT_COLUMNS)
    assert rows[0]["a_inside"] and not rows[0]["c_inside"] and rows[1]["a_inside"] and rows[1]["c_inside"]
    assert rows[0]["a_err_pct"] == pytest.approx(1.0) and rows[0]["c_lo_pct"] == pytest.approx(-1.5)
    _print_summary(rows)
    out = capsys.readouterr().out.splitlines()
    assert out[0].startswith("linear16  over 1 seeds: 1 of 2 intervals hold the truth")
    assert "a: RMS error 1.00 %, mean +1.00 %, stated sigma 1.22 %" in out[0]
    assert out[1].startswith("srgb8     over 1 seeds: 2 of 2 intervals hold the truth")
    _print_fit(r, rows)
    out = capsys.readouterr().out.splitlines()
    assert "(truth inside)" in out[1] and "(truth OUTSIDE; identified); chi^2/dof 12.0/58" in out[1]
    assert "(truth inside)" in out[2] and "(truth inside; identified)" in out[2]
    assert out[3].startswith("JPEG - 16-bit: a ")


def test_run_fit_names_a_bad_truth_before_rendering(tmp_path: Path):
    from airr.bench.jpeg_chain import run_fit

    with pytest.raises(ValueError, match=r"jpeg_chain: truth c_mm=-0.2 must be a finite number > 0"):
        run_fit(out=tmp_path, truth={"c_mm": -0.2})
    assert not any(tmp_path.iterdir())  # nothing rendered or written


def test_work_dir_keeps_out_and_removes_its_own_temporary_folder(tmp_path: Path):
    from airr.bench.jpeg_chain import _work_dir

    with _work_dir(tmp_path / "kept", "jpeg_chain_test_") as d:
        (d / "x").write_text("1")
    assert (tmp_path / "kept" / "x").read_text() == "1"
    with _work_dir(None, "jpeg_chain_test_") as d:
        (d / "x").write_text("1")
        made = d
    assert not made.exists()


@pytest.mark.parametrize("argv, says", [
    (["csv=out.csv"], "csv='out.csv' needs fit=true"),
    (["seed=[0,1]"], "several seed values (seed=[0, 1]) need fit=true"),
    (["fit=true", "c_mm=-0.2"], "truth c_mm=-0.2 must be a finite number > 0"),
])
def test_the_command_refuses_settings_that_do_not_go_together(argv, says, tmp_path: Path, capsys):
    """Before anything is rendered or written: one line, exit status 2."""
    from airr.bench.jpeg_chain import main

    with pytest.raises(SystemExit) as exit_:
        main([*argv, f"out={tmp_path / 'o'}"])
    assert exit_.value.code == 2
    err = capsys.readouterr().err
    assert err.startswith(f"python -m airr.bench.jpeg_chain: {says}") and err.count("\n") == 1
    assert not (tmp_path / "o").exists()
