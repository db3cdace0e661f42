"""The single benchmarks are modules of airr.bench (``python -m airr.bench.<name>``): each
imports without a path hack, says how it is run, and the cheap ones run in a tiny form."""
from __future__ import annotations

import importlib
import pathlib

import pytest

#: Every benchmark command that lives in airr.bench (benchmarks/ keeps mtf_accuracy.py and
#: mtf_stability.py until they move too).
COMMANDS = ["corner_cube", "default_fit", "display_edge", "mtf_speed", "mtf_stray_paths", "reduced_model", "render_speed"]


@pytest.mark.parametrize("name", COMMANDS)
def test_help_names_the_module_command(name, capsys):
    mod = importlib.import_module(f"airr.bench.{name}")
    with pytest.raises(SystemExit) as exit_:
        mod.main(["--help"])
    assert exit_.value.code == 0
    assert f"usage: python -m airr.bench.{name}" in capsys.readouterr().out


def test_no_benchmark_reaches_for_sys_path(repo_root):
    offenders = {p.name for p in [*(repo_root / "airr" / "bench").glob("*.py"), *(repo_root / "benchmarks").glob("*.py")]
                 if "sys.path.insert" in p.read_text()}
    # benchmarks/mtf_stability.py imports benchmarks/mtf_accuracy.py through sys.path until both move
    assert offenders <= {"mtf_accuracy.py", "mtf_stability.py"}, offenders


def test_corner_cube_prints_throughputs(tmp_path, capsys):
    from airr.bench.corner_cube import main

    record = tmp_path / "cc.json"
    assert main(["--n-rays", "2000", "--repeat", "1", "--record", str(record)]) == 0
    out = capsys.readouterr().out
    assert "M rays/s" in out and "M samples/s" in out and record.is_file()


@pytest.mark.slow
def test_mtf_speed_writes_its_csv_where_asked(tmp_path, capsys):
    from airr.bench.mtf_speed import main

    main(["--repeats", "2", "--out", str(tmp_path / "b")])  # exit status: whether the targets were met (load)
    lines = (tmp_path / "b" / "mtf_speed.csv").read_text().splitlines()
    assert lines[0].startswith("case,median_wall_ms") and len(lines) - 1 in (3, 5)  # 5 rows: 2 thread counts
    assert "wrote" in capsys.readouterr().out


@pytest.mark.slow
def test_reduced_model_prints_its_timing(capsys):
    from airr.bench.reduced_model import main

    main(["--repeats", "1"])
    out = capsys.readouterr().out
    assert "forward:" in out and "forward+backward:" in out and "ms wall" in out


def test_the_benchmarks_folder_holds_only_the_two_mtf_scripts(repo_root):
    scripts = sorted(p.name for p in (repo_root / "benchmarks").glob("*.py"))
    assert scripts == ["mtf_accuracy.py", "mtf_stability.py"], (
        f"benchmarks/ has {scripts}: a new benchmark belongs in airr/bench/ as a python -m airr.bench.<name> module")
    assert pathlib.Path(importlib.import_module("airr.bench.render_speed").__file__).parent == repo_root / "airr" / "bench"
