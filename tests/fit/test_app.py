"""The ``airr-fit`` app in subprocesses: bad input is one clear line, nothing half-written."""
from __future__ import annotations

import pathlib

import pytest

from tests.fit.conftest import copy_dataset, edit_manifest, run_fit, stderr_lines


def _assert_one_line_error(proc, *words):
    lines = stderr_lines(proc)
    assert proc.returncode == 2, proc.stderr[-2000:]
    assert len(lines) == 1, lines
    assert lines[0].startswith("airr-fit: error:"), lines
    assert "Traceback" not in proc.stderr
    for w in words:
        assert w in lines[0], (w, lines[0])


def _assert_nothing_written(out: pathlib.Path):
    assert not (out / "results.json").exists() and not (out / "checkpoint.json").exists()
    assert not any(out.glob("*.png")) if out.exists() else True
    assert not out.exists(), sorted(p.name for p in out.iterdir())


@pytest.mark.slow
@pytest.mark.parametrize(
    "override, words",
    [
        ("stages.joint.iteratons=3", ["iteratons"]),
        ("render.spp=many", ["spp", "many"]),
        ("mtf=exakt", ["exakt"]),
        ("scene.sourc_texture_resolution=2048", ["sourc_texture_resolution"]),
        ("scene.k_lobes=20", ["scene.k_lobes", "set model.k_lobes"]),
        ("model=autoo", ["autoo"]),
        ("model.kind=bogus", ["kind='bogus'", "rendered, analytic, auto"]),
    ],
)
def test_config_typo_is_one_line(tmp_path, override, words):
    out = tmp_path / "run"
    proc = run_fit([override, f"hydra.run.dir={out}"], tmp_path)
    _assert_one_line_error(proc, "config", *words)
    _assert_nothing_written(out)


def test_missing_dataset_folder(tmp_path):
    out = tmp_path / "run"
    proc = run_fit([f"data.root={tmp_path / 'nowhere'}", f"hydra.run.dir={out}"], tmp_path)
    _assert_one_line_error(proc, "nowhere", "does not exist")
    _assert_nothing_written(out)


def _bad_dataset(tmp_path, mutate):
    root = copy_dataset(tmp_path / "ds")
    mutate(root)
    out = tmp_path / "run"
    return run_fit([f"data.root={root}", f"hydra.run.dir={out}", "progress=false"], tmp_path), out


def _midair(doc):
    return [e for e in doc["images"] if e["kind"] == "midair"]


@pytest.mark.slow
def test_missing_image_file(tmp_path):
    proc, out = _bad_dataset(tmp_path, lambda r: (r / "midair_L100_a00.png").unlink())
    _assert_one_line_error(proc, "midair_L100_a00.png")
    _assert_nothing_written(out)


@pytest.mark.slow
def test_unknown_kind(tmp_path):
    def mutate(root):
        edit_manifest(root, lambda d: _midair(d)[1].update(kind="banana"))

    proc, out = _bad_dataset(tmp_path, mutate)
    _assert_one_line_error(proc, "banana")
    _assert_nothing_written(out)


@pytest.mark.slow
def test_negative_distance(tmp_path):
    def mutate(root):
        edit_manifest(root, lambda d: _midair(d)[2].update(floating_distance_mm=-150.0))

    proc, out = _bad_dataset(tmp_path, mutate)
    _assert_one_line_error(proc, "-150")
    _assert_nothing_written(out)


@pytest.mark.slow
def test_unreadable_image(tmp_path):
    proc, out = _bad_dataset(tmp_path, lambda r: (r / "midair_L150_a00.png").write_bytes(b"not a png at all"))
    _assert_one_line_error(proc, "midair_L150_a00.png")
    _assert_nothing_written(out)


@pytest.mark.slow
def test_no_zero_degree_captures(tmp_path):
    def mutate(root):
        edit_manifest(
            root, lambda d: d.update(images=[e for e in d["images"] if float(e["observation_angle_deg"]) != 0.0])
        )

    proc, out = _bad_dataset(tmp_path, mutate)
    _assert_one_line_error(proc, "0")
    assert "0-degree" in proc.stderr or "0 deg" in proc.stderr or "observation_angle" in proc.stderr
    _assert_nothing_written(out)
