"""The single benchmarks are modules of airr.bench (``python -m airr.bench.<name>``): each
imports without a path hack, takes its settings as Hydra ``key=value`` overrides of a typed
schema (airr.bench.command), says how it is run, and the cheap ones run in a tiny form."""
from __future__ import annotations

import importlib
import pathlib

import pytest

#: Every single benchmark command; all of them live in airr.bench.
COMMANDS = ["corner_cube", "default_fit", "display_edge", "jpeg_chain", "mtf_accuracy", "mtf_speed", "mtf_stability",
            "mtf_stray_paths", "parity", "parity_fit", "precompensation", "real_captures", "real_prediction",
            "reduced_model", "render_speed", "rendered_bias"]


def test_every_benchmark_module_is_listed(repo_root):
    singles = {p.stem for p in (repo_root / "airr" / "bench").glob("*.py")
               if p.stem != "command" and ("run_command(PROG" in p.read_text() or "argparse" in p.read_text())}
    assert singles == set(COMMANDS)


@pytest.mark.parametrize("name", COMMANDS)
def test_help_names_the_module_command_and_its_settings(name, capsys):
    mod = importlib.import_module(f"airr.bench.{name}")
    assert mod.main(["--help"]) == 0
    out = capsys.readouterr().out
    assert out.startswith(f"usage: python -m airr.bench.{name} [KEY=VALUE ...]")
    assert "settings (defaults; ??? : must be given):" in out


@pytest.mark.parametrize("name", COMMANDS)
def test_a_misspelt_setting_is_one_line_and_exit_status_2(name, capsys):
    mod = importlib.import_module(f"airr.bench.{name}")
    with pytest.raises(SystemExit) as exit_:
        mod.main(["no_such_setting=1"])
    assert exit_.value.code == 2
    err = capsys.readouterr().err
    assert err.startswith(f"python -m airr.bench.{name}: bad config: Could not override 'no_such_setting'")
    assert err.count("\n") == 1


@pytest.mark.parametrize("name", COMMANDS)
def test_no_benchmark_parses_its_own_arguments(name):
    source = pathlib.Path(importlib.import_module(f"airr.bench.{name}").__file__).read_text()
    assert "argparse" not in source and "run_command(PROG" in source


def test_no_benchmark_reaches_for_sys_path(repo_root):
    offenders = {p.name for p in (repo_root / "airr" / "bench").glob("*.py") if "sys.path.insert" in p.read_text()}
    assert not offenders, offenders


def test_corner_cube_prints_throughputs(tmp_path, capsys):
    from airr.bench.corner_cube import main

    record = tmp_path / "cc.json"
    assert main(["n_rays=2000", "repeat=1", f"record={record}"]) == 0
    out = capsys.readouterr().out
    assert "M rays/s" in out and "M samples/s" in out and record.is_file()


@pytest.mark.slow
def test_mtf_speed_writes_its_csv_where_asked(tmp_path, capsys):
    from airr.bench.mtf_speed import main

    main(["repeats=2", f"out={tmp_path / 'b'}"])  # exit status: whether the targets were met (load)
    lines = (tmp_path / "b" / "mtf_speed.csv").read_text().splitlines()
    # the exact row, then per thread count: geometry given, fit before (NumPy), fit after (torch)
    assert lines[0].startswith("case,median_wall_ms") and len(lines) - 1 in (4, 7)  # 7 rows: 2 thread counts
    assert "wrote" in capsys.readouterr().out


def test_mtf_speed_against_a_revision_that_does_not_exist_is_one_line(tmp_path, capsys):
    from airr.bench.mtf_speed import main

    with pytest.raises(SystemExit) as exit_:  # refused before anything is timed or written
        main(["against=no-such-revision", f"out={tmp_path / 'b'}"])
    assert exit_.value.code == 2
    err = capsys.readouterr().err
    assert err.startswith("python -m airr.bench.mtf_speed: against='no-such-revision': cannot read ")
    assert err.count("\n") == 1 and not (tmp_path / "b").exists()


def test_mtf_speed_against_from_an_installed_package_says_it_needs_a_checkout(tmp_path, monkeypatch, capsys):
    import airr.bench.mtf_speed as mtf_speed

    # an installed package: airr._resources finds no checkout (git must not run in site-packages)
    monkeypatch.setattr(mtf_speed, "checkout_root", lambda: None)
    with pytest.raises(SystemExit) as exit_:
        mtf_speed.main(["against=HEAD", f"out={tmp_path / 'b'}"])
    assert exit_.value.code == 2
    assert capsys.readouterr().err == ("python -m airr.bench.mtf_speed: against='HEAD' needs airr run from its git "
                                       "checkout (or an editable install); this airr is an installed package\n")
    assert not (tmp_path / "b").exists()


@pytest.mark.slow
def test_reduced_model_prints_its_timing(capsys):
    from airr.bench.reduced_model import main

    assert main(["repeats=1"]) == 0
    out = capsys.readouterr().out
    assert "forward:" in out and "forward+backward:" in out and "ms wall" in out


def test_the_mtf_benchmarks_write_their_rows_through_one_csv_writer():
    from airr.bench import charts, mtf_accuracy, mtf_stability, mtf_stray_paths

    assert mtf_accuracy.write_csv is mtf_stability.write_csv is mtf_stray_paths.write_csv is charts.write_csv


def test_mtf_stray_paths_refuses_a_scene_index_outside_the_ablation_scenes(tmp_path, capsys):
    from airr.bench.mtf_stray_paths import main

    with pytest.raises(SystemExit) as exit_:  # refused before anything renders or is written
        main(["scenes=[0,3]", f"out={tmp_path / 'b'}"])
    assert exit_.value.code == 2
    assert capsys.readouterr().err == ("python -m airr.bench.mtf_stray_paths: scenes=[0, 3]: must be a non-empty list "
                                       "of indices into ablation.scenes of conf/notebooks/full.yaml, 0 to 2\n")
    assert not (tmp_path / "b").exists()


@pytest.mark.slow
def test_real_captures_measures_the_bundled_dataset(repo_root, tmp_path, capsys):
    from airr.bench.real_captures import CSV_PATH, FIGURE_PATH, main

    assert main([f"dataset={repo_root / 'data' / 'real' / 'uec-2024-09-06' / 'dataset'}", f"out={tmp_path}"]) == 0
    lines = (tmp_path / CSV_PATH).read_text().splitlines()
    assert lines[0].startswith("file,floating_distance_mm,observation_angle_deg,n_edges,mean_mtf_f1") and len(lines) > 2
    assert (tmp_path / FIGURE_PATH).stat().st_size > 0
    out = capsys.readouterr().out
    assert "weighted line (f<=1" in out and "L=300 shots" in out


def test_real_captures_refuses_a_folder_without_ingest_json(tmp_path, capsys):
    from airr.bench.real_captures import main

    with pytest.raises(SystemExit) as exit_:
        main([f"dataset={tmp_path}", f"out={tmp_path / 'o'}"])
    assert exit_.value.code == 2
    err = capsys.readouterr().err
    assert err.startswith(f"python -m airr.bench.real_captures: dataset={str(tmp_path)!r} has no ingest.json") and err.count("\n") == 1
    assert not (tmp_path / "o").exists()


def test_there_is_no_benchmarks_folder(repo_root):
    assert not (repo_root / "benchmarks").exists(), (
        "a top-level benchmarks folder is back: a new benchmark belongs in airr/bench/ as a python -m airr.bench.<name> module")
    assert pathlib.Path(importlib.import_module("airr.bench.render_speed").__file__).parent == repo_root / "airr" / "bench"


def test_real_prediction_draws_the_fitted_plate_beside_the_photos(repo_root, tmp_path, capsys):
    from airr.bench.real_prediction import CSV_PATH, FIGURE_PATH, main

    results = repo_root / "data/benchmarks/real_mmap_fit/results.json"
    # a labelled entry: LABEL=PATH quoted inside Hydra's list (an unquoted = there is a syntax error)
    assert main([f"dataset={repo_root / 'data/real/uec-2024-09-06/dataset'}", f"results=['fit={results}']", "spp=64",
                 f"out={tmp_path}"]) == 0
    rows = (tmp_path / CSV_PATH).read_text().splitlines()
    # the seven 0-degree distances, then the MAPE of the plate alone and with the median blur
    assert [r.split(",")[0] for r in rows[1:8]] == ["150", "200", "250", "300", "350", "400", "450"]
    mape = [float(v) for v in rows[8].split(",")[4:]]
    assert len(mape) == 2 and all(0 < v < 100 for v in mape)
    assert (tmp_path / FIGURE_PATH).stat().st_size > 0
    assert "MAPE fit + median camera blur" in capsys.readouterr().out


def test_real_prediction_refuses_a_missing_results_file(repo_root, tmp_path, capsys):
    from airr.bench.real_prediction import main

    with pytest.raises(SystemExit) as exit_:  # refused before anything is rendered or written
        main([f"dataset={repo_root / 'data/real/uec-2024-09-06/dataset'}", f"results=[{tmp_path / 'none.json'}]",
              f"out={tmp_path / 'o'}"])
    assert exit_.value.code == 2
    err = capsys.readouterr().err
    assert err.startswith(f"python -m airr.bench.real_prediction: results entry {str(tmp_path / 'none.json')!r} is not a file")
    assert err.count("\n") == 1 and not (tmp_path / "o").exists()


def test_real_prediction_reads_an_unquoted_label_in_its_list_as_a_syntax_error(repo_root, tmp_path, capsys):
    """Its docstring's advice: LABEL=PATH inside Hydra's list must be quoted (results=['fit=PATH'])."""
    from airr.bench.real_prediction import main

    with pytest.raises(SystemExit) as exit_:
        main([f"dataset={repo_root / 'data/real/uec-2024-09-06/dataset'}", f"results=[fit={tmp_path / 'r.json'}]"])
    assert exit_.value.code == 2
    assert capsys.readouterr().err.startswith("python -m airr.bench.real_prediction: bad config: ")


def test_precompensation_refuses_a_missing_results_file(tmp_path, capsys):
    from airr.bench.precompensation import main

    with pytest.raises(SystemExit) as exit_:  # refused before anything is rendered or written
        main([f"results={tmp_path / 'none.json'}", f"out={tmp_path / 'o' / 'p.csv'}"])
    assert exit_.value.code == 2
    err = capsys.readouterr().err
    assert err == f"python -m airr.bench.precompensation: results={str(tmp_path / 'none.json')!r} does not exist\n"
    assert not (tmp_path / "o").exists()


def test_a_setting_named_like_a_fit_config_group_is_the_setting(monkeypatch):
    import airr.fit  # noqa: F401  (registers the groups mtf, model, data, ... in Hydra's ConfigStore)
    import airr.bench.default_fit as default_fit

    seen = []
    monkeypatch.setattr(default_fit, "_run", lambda s: seen.append((s.mtf, s.model)))
    assert default_fit.main(["mtf=exact", "model=analytic"]) == 0
    assert seen == [("exact", "analytic")]


def test_a_sweep_checks_each_job_and_stops_at_the_bad_one(monkeypatch, tmp_path, capsys):
    import airr.bench.default_fit as default_fit

    seen = []
    monkeypatch.setattr(default_fit, "_run", lambda s: seen.append(s.mtf))
    assert default_fit.main(["-m", "mtf=surrogate,exact", f"hydra.sweep.dir={tmp_path / 'a'}"]) == 0
    assert seen == ["surrogate", "exact"]
    with pytest.raises(SystemExit) as exit_:
        default_fit.main(["-m", "mtf=exact,bogus", f"hydra.sweep.dir={tmp_path / 'b'}"])
    assert exit_.value.code == 2 and seen == ["surrogate", "exact", "exact"]
    assert capsys.readouterr().err.startswith("python -m airr.bench.default_fit: mtf='bogus': must be one of")
