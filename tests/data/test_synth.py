"""The synthesiser (airr.data.synth), the airr-synth app and the bundled dataset."""
from __future__ import annotations

import os
import pathlib
import subprocess
import sys

import pytest
import yaml

import airr
from airr.data import DatasetError, load_dataset
from airr.data.synth import (
    GroundTruth,
    NoiseConfig,
    SynthError,
    blocked_view,
    capture_plan,
    load_truth,
    synthesize,
)
from airr.render.stray import surface_ghost
from airr.scene import SceneConfig

TRUTH = GroundTruth.from_mapping(
    {
        "c_mm": 0.5,
        "angles": [
            {"observation_angle_deg": 0, "a": 1400, "mu": 0.85},
            {"observation_angle_deg": 20, "a": 1280, "mu": 0.7},
            {"observation_angle_deg": 30, "a": 1160, "mu": 0.6},
        ],
    }
)
TINY = SceneConfig(resolution=32, retroreflector_distance_mm=400.0)
FAST = {"spp": 8, "texture_resolution": 512}


def _tiny(out, **kw):
    args = {**FAST, **kw}
    return synthesize(TRUTH, TINY, [50, 150], [0, 20], out, **args)


def _bright_mean(img):
    return float(img[:, -8:].mean())  # the bright side, 6+ pixels of 0.4 mm from the edge


@pytest.fixture(scope="module")
def tiny_dataset(tmp_path_factory):
    return _tiny(tmp_path_factory.mktemp("synth") / "ds")


def test_tiny_dataset_loads_and_round_trips(tiny_dataset):
    ds = load_dataset(tiny_dataset.root)
    assert ds.floating_distances(angle=0) == [50.0, 150.0]
    assert ds.observation_angles() == [0.0, 20.0]
    assert ds.floating_distances(angle=20) == [50.0]  # layout "stages"
    assert len(ds.sources()) == 2 and all(s.floating_distance_mm is None for s in ds.sources())
    assert ds.scene.retroreflector_distance_mm == 400.0 and ds.scene.resolution == 32
    truth = load_truth(ds.root / "ground_truth.yaml")
    assert truth == GroundTruth(TRUTH.c_mm, tuple(TRUTH.at(a) for a in (0, 20)))
    manifest = yaml.safe_load((ds.root / "manifest.yaml").read_text())
    assert manifest["generator"]["spp"] == 8 and manifest["generator"]["noise"]["bits"] == 16
    assert "python -m airr.synth" in (ds.root / "README.md").read_text()
    assert not [p for p in ds.root.parent.iterdir() if p.name.startswith(".ds.")]  # no leftovers


def test_decoded_images_keep_luminance_units_and_mu(tiny_dataset):
    """Decoding undoes the exposure: the source's bright side reads bright_level, and the
    luminance ratio less the surface ghost's, over a noise-free mu=1 render of the same view,
    gives the truth's mu.

    Tolerances: the bright-side means average 256 pixels with ~0.7% (source) or ~1.7%
    (mid-air) shot noise each, plus Monte Carlo noise at 8 spp; 1.5% on mu is ~5 sigma.
    """
    ds = tiny_dataset
    for src in ds.sources():
        assert _bright_mean(src.image) == pytest.approx(TINY.bright_level, rel=0.01)
    for cap in ds.midair():
        t = TRUTH.at(cap.observation_angle_deg)
        ratio = _bright_mean(cap.image) / _bright_mean(ds.source_for(cap).image)
        scene = ds.scene_for(cap)
        view = _bright_mean(airr.render_source(scene, spp=8, seed=99))
        unit = _bright_mean(airr.render_midair(scene, t.a, TRUTH.c_mm, 1.0, spp=32, seed=99)) / view
        ghost = _bright_mean(surface_ghost(scene, spp=32, seed=98)) / view
        assert (ratio - ghost) / unit == pytest.approx(t.mu, rel=0.015), cap


def test_mid_air_captures_hold_the_surface_ghost(tmp_path):
    """surface_reflection (default true) adds the sheet's surface-reflection ghost to every
    mid-air image: at 0 deg, L = 50 mm it is 1.6 % of the luminance ratio (measured), the
    difference between the two datasets here (noise off, the same seeds; tolerance: the
    ghost's Monte Carlo noise at 8 spp over 256 pixels, ~0.1 % of the ratio, x3)."""
    quiet = {"shot_noise": False, "read_noise_e": 0.0}
    scene_off = TINY.replace(surface_reflection=False)
    on = synthesize(TRUTH, TINY, [50], [0], tmp_path / "on", noise=quiet, **FAST)
    off = synthesize(TRUTH, scene_off, [50], [0], tmp_path / "off", noise=quiet, **FAST)
    assert on.scene.surface_reflection and not off.scene.surface_reflection  # in the manifest
    assert "surface-reflection ghost added" in (on.root / "README.md").read_text()
    r_on, r_off = (_bright_mean(d.midair()[0].image) / _bright_mean(d.sources()[0].image) for d in (on, off))
    assert r_on / r_off - 1.0 == pytest.approx(0.016, abs=0.003)


def test_noise_model_shot_and_quantisation(tmp_path):
    """Without shot and read noise the codes are the rounded means; with them the bright
    side's pixel spread is the Poisson one (sqrt(N) electrons, N = photons at the level)."""
    quiet = _tiny(tmp_path / "quiet", noise={"shot_noise": False, "read_noise_e": 0.0})
    noisy = _tiny(tmp_path / "noisy", noise={"photons_at_bright": 2000.0, "read_noise_e": 0.0})
    q = quiet.sources()[0].image[:, -8:]
    n = noisy.sources()[0].image[:, -8:]
    assert float(q.std()) < 2e-3  # Monte Carlo noise of the edge render only
    rel = float(n.std() / n.mean())
    assert rel == pytest.approx(2000.0 ** -0.5, rel=0.25)  # 256 pixels: std of std ~5%


def test_atomic_when_a_render_fails(tmp_path, monkeypatch):
    calls = []

    def broken(*args, **kwargs):
        calls.append(1)
        raise RuntimeError("renderer exploded")

    monkeypatch.setattr(airr, "render_midair", broken)
    with pytest.raises(RuntimeError, match="renderer exploded"):
        _tiny(tmp_path / "ds")
    assert calls and not (tmp_path / "ds").exists()
    assert list(tmp_path.iterdir()) == []


def test_atomic_when_writing_fails_keeps_the_old_dataset(tiny_dataset, tmp_path, monkeypatch):
    import shutil

    import airr.data.synth as synth

    out = tmp_path / "ds"
    shutil.copytree(tiny_dataset.root, out)
    before = sorted(p.name for p in out.iterdir())

    def broken(root):
        raise DatasetError("check failed")

    monkeypatch.setattr(synth, "load_dataset", broken)
    with pytest.raises(DatasetError, match="check failed"):
        _tiny(out, overwrite=True)
    assert sorted(p.name for p in out.iterdir()) == before
    assert [p.name for p in tmp_path.iterdir()] == ["ds"]


def test_out_is_protected(tiny_dataset, tmp_path):
    (tmp_path / "notes").mkdir()
    (tmp_path / "notes" / "a.txt").write_text("keep")
    with pytest.raises(SynthError, match=r"out='.*notes' is not empty; pass overwrite=true"):
        _tiny(tmp_path / "notes")
    with pytest.raises(SynthError, match=r"is not empty and is not a dataset \(no manifest\.yaml\)"):
        _tiny(tmp_path / "notes", overwrite=True)
    assert (tmp_path / "notes" / "a.txt").read_text() == "keep"
    (tmp_path / "file").write_text("x")
    with pytest.raises(SynthError, match=r"exists and is not a folder"):
        _tiny(tmp_path / "file")


@pytest.mark.parametrize(
    "kwargs, pattern",
    [
        ({"angles": [20]}, r"angles=\[20\.0\] must include 0"),
        ({"angles": [0, 10]}, r"ground truth has no entry at observation_angle_deg=10; it has: 0, 20, 30"),
        ({"distances": [-50]}, r"distances\[0\]=-50 must be a finite number > 0 \(mm\)$"),
        ({"angles": [0, 45]}, r"angles\[1\]=45 must be a finite number >= -40 and <= 40 \(degrees\)$"),
        ({"spp": 0}, r"spp=0 must be an integer >= 1"),
        ({"seed": True}, r"seed=True must be an integer from 0 to 4294866$"),
        ({"seed": 4294867}, r"seed=4294867 must be an integer from 0 to 4294866$"),  # render seeds: 32 bits
        ({"noise": {"black_level": 128, "bits": 8}}, r"noise\.black_level=128 must be an integer from 0 to 127$"),
        ({"noise": {"headroom": float("nan")}}, r"noise\.headroom=nan must be a finite number > 0 and <= 1$"),
        ({"noise": {"bits": 20}}, r"noise\.bits=20 must be an integer from 8 to 16$"),
        ({"layout": "diag"}, r"layout='diag' is unknown; allowed: stages, grid"),
        ({"scene": TINY.replace(retroreflector_distance_mm=150.0), "angles": [0, 30], "distances": [250]},
         r"no mid-air image at observation_angle_deg=30.0 with floating_distance_mm=250.0 and "
         r"retroreflector_distance_mm=150.0: the camera ray .* reaches the sheet before the beam splitter"),
    ],
)
def test_bad_input_writes_nothing(tmp_path, kwargs, pattern):
    args = {"truth": TRUTH, "scene": TINY, "distances": [50], "angles": [0, 20], "out": tmp_path / "ds", **FAST}
    args.update(kwargs)
    with pytest.raises(SynthError, match=pattern):
        synthesize(**args)
    assert list(tmp_path.iterdir()) == []


def test_blocked_view_geometry():
    """tan(angle) < d_rr / (L + d_rr) at positive angles; the display hides the sheet at
    steep negative ones (docs/design-notes.md, section 3 geometry, infinite planes)."""
    s = SceneConfig()
    assert blocked_view(s.replace(floating_distance_mm=50, observation_angle_deg=30)) is None
    assert "beam splitter" in blocked_view(s.replace(floating_distance_mm=50, observation_angle_deg=40))
    assert "display hides" in blocked_view(s.replace(floating_distance_mm=50, observation_angle_deg=-30))
    assert blocked_view(s.replace(floating_distance_mm=50, observation_angle_deg=40, retroreflector_distance_mm=400)) is None


def test_capture_plan():
    assert capture_plan([100, 50], [20, 0], "stages") == [(50, 0.0), (100, 0.0), (50, 20)]
    assert capture_plan([100, 50], [20, 0], "grid") == [(50, 0), (100, 0), (50, 20), (100, 20)]


def test_truth_files(tmp_path):
    good = tmp_path / "t.yaml"
    good.write_text(yaml.safe_dump(TRUTH.to_mapping()))
    assert load_truth(good) == TRUTH
    results = tmp_path / "results.json"  # a fit's results may carry more keys: ignored
    import json

    results.write_text(json.dumps({**TRUTH.to_mapping(), "loss": 1e-3}))
    assert load_truth(results) == TRUTH
    bad = [
        ({"c_mm": 0.5, "angles": [{"observation_angle_deg": 0, "a": 700, "mu": 1.2}]}, r"angles\[0\]\.mu=1\.2 must be a finite number >= 0 and <= 1$"),
        ({"c_mm": -1, "angles": []}, r"c_mm=-1 must be a finite number > 0 \(mm\)$"),
        ({"c_mm": 0.5, "angels": []}, r"unknown key\(s\) angels"),
        ({"c_mm": 0.5, "angles": [{"observation_angle_deg": 0, "a": 700}]}, r"angles\[0\]\.mu is missing"),
        ({"c_mm": 0.5, "angles": [{"observation_angle_deg": 0, "a": 7, "mu": 1}] * 2}, r"angles\[1\]\.observation_angle_deg=0 appears twice"),
    ]
    for doc, pattern in bad:
        good.write_text(yaml.safe_dump(doc))
        with pytest.raises(SynthError, match=pattern):
            load_truth(good)
    with pytest.raises(SynthError, match=r"truth file '.*nope\.yaml' does not exist"):
        load_truth(tmp_path / "nope.yaml")


# --- the app ----------------------------------------------------------------------------------


def _cli(repo_root, *args, cwd=None, timeout=120):
    env = {**os.environ, "PYTHONPATH": str(repo_root)}
    env.pop("HYDRA_FULL_ERROR", None)
    return subprocess.run(
        [sys.executable, "-m", "airr.synth", *args],
        cwd=cwd or repo_root,
        env=env,
        capture_output=True,
        text=True,
        timeout=timeout,
    )


BAD_CLI = [
    (["sed=1"], r"bad config: Could not override 'sed'.*Key 'sed' not in 'SynthConfig'"),
    (["spp=many"], r"bad config: .*'many'.* could not be converted to Integer; full_key: spp"),
    (["scene.resolutoin=3"], r"bad config: .*Key 'resolutoin' not in 'SceneConfig'"),
    (["truth_file=missing_truth.yaml"], r"truth_file='missing_truth\.yaml' does not exist \(looked in"),
    (["out=FULL"], r"out='.*full' is not empty; pass overwrite=true"),
    (["scene.resolution=-4", "out=OUT"], r"scene: SceneConfig: resolution=-4 must be an integer >= 1"),
    (["angles_deg=[10]", "out=OUT"], r"angles=\[10\.0\] must include 0"),
]
BAD_CLI_IDS = ["typo", "wrong-type", "scene-typo", "missing-truth", "non-empty-out", "bad-scene", "no-zero-angle"]


def _bad_cli_args(tmp_path, args):
    (tmp_path / "full").mkdir()
    (tmp_path / "full" / "keep.txt").write_text("x")
    return [a.replace("OUT", str(tmp_path / "ds")).replace("FULL", str(tmp_path / "full")) for a in args]


def _check_one_line(stderr, stdout, pattern, tmp_path):
    import re

    lines = stderr.strip().splitlines()
    assert len(lines) == 1, stderr
    assert lines[0].startswith("airr-synth: ")
    assert "Traceback" not in stderr + stdout
    assert re.search(pattern, lines[0]), lines[0]
    assert not (tmp_path / "ds").exists()
    assert sorted(p.name for p in (tmp_path / "full").iterdir()) == ["keep.txt"]


@pytest.mark.parametrize("args, pattern", BAD_CLI, ids=BAD_CLI_IDS)
def test_cli_bad_input_is_one_line(repo_root, tmp_path, monkeypatch, capfd, args, pattern):
    """In process (fast): main() exits with status 2 and one line on stderr."""
    from airr.synth import main

    monkeypatch.chdir(repo_root)
    monkeypatch.setattr(sys, "argv", ["airr-synth"])
    with pytest.raises(SystemExit) as info:
        main(_bad_cli_args(tmp_path, args))
    assert info.value.code == 2
    out, err = capfd.readouterr()
    _check_one_line(err, out, pattern, tmp_path)


@pytest.mark.slow
@pytest.mark.parametrize("case", ["typo", "non-empty-out"])
def test_cli_bad_input_in_a_subprocess(repo_root, tmp_path, case):
    """The real command line: exit status 2, one line, no traceback (Hydra's own reporting
    and Python's are both kept out)."""
    args, pattern = BAD_CLI[BAD_CLI_IDS.index(case)]
    proc = _cli(repo_root, *_bad_cli_args(tmp_path, args))
    assert proc.returncode == 2, proc
    _check_one_line(proc.stderr, proc.stdout, pattern, tmp_path)


@pytest.mark.slow
def test_cli_runs_from_another_directory(repo_root, tmp_path):
    """The default truth file resolves from any cwd; ``out`` is relative to the cwd."""
    proc = _cli(
        repo_root,
        "out=ds", "spp=4", "texture_resolution=256", "scene.resolution=16",
        "distances_mm=[50]", "angles_deg=[0,10]", "noise.bits=12",
        cwd=tmp_path,
    )
    assert proc.returncode == 0, proc.stderr
    ds = load_dataset(tmp_path / "ds")
    assert ds.observation_angles() == [0.0, 10.0]
    assert load_truth(tmp_path / "ds" / "ground_truth.yaml") == GroundTruth(
        0.5, tuple(load_truth(repo_root / "conf/truth/default.yaml").at(a) for a in (0, 10))
    )
    readme = (tmp_path / "ds" / "README.md").read_text()
    assert "python -m airr.synth out=ds spp=4" in readme
    assert sorted(p.name for p in tmp_path.iterdir()) == ["ds"]  # Hydra wrote nothing else


def test_config_composes(repo_root):
    """conf/synth.yaml composes against the schema; its defaults made the bundled dataset."""
    from hydra import compose, initialize_config_dir
    from omegaconf import OmegaConf

    from airr.synth import SynthConfig

    with initialize_config_dir(config_dir=str(repo_root / "conf"), version_base="1.3"):
        cfg = OmegaConf.to_object(compose(config_name="synth"))
    assert isinstance(cfg, SynthConfig) and isinstance(cfg.noise, NoiseConfig)
    assert isinstance(cfg.scene, SceneConfig)
    cfg.scene.validate()
    manifest = yaml.safe_load((repo_root / "data/synthetic/manifest.yaml").read_text())
    gen = manifest["generator"]
    assert (gen["spp"], gen["texture_resolution"], gen["seed"], gen["layout"]) == (
        cfg.spp, cfg.texture_resolution, cfg.seed, cfg.layout,
    )
    assert gen["noise"] == OmegaConf.to_container(OmegaConf.structured(cfg.noise))
    truth = load_truth(repo_root / cfg.truth_file)
    assert load_truth(repo_root / "data/synthetic/ground_truth.yaml") == truth


# --- the bundled dataset ----------------------------------------------------------------------


def test_bundled_dataset(repo_root):
    root = repo_root / "data" / "synthetic"
    ds = load_dataset(root)
    truth = load_truth(root / "ground_truth.yaml")  # strict: the results.json schema only
    assert ds.floating_distances(angle=0) == [50.0, 100.0, 150.0, 200.0, 250.0]
    assert ds.observation_angles() == [0.0, 10.0, 20.0, 30.0, 40.0]
    assert ds.floating_distances(angle=40) == [50.0]
    assert [t.observation_angle_deg for t in truth.angles] == ds.observation_angles()
    assert ds.scene.resolution == 128 and ds.scene.ray_shift and ds.scene.effective_area
    for cap in ds.midair():
        assert cap.image.shape == (128, 128)
        ratio = _bright_mean(cap.image) / _bright_mean(ds.source_for(cap).image)
        assert 0.02 < ratio < 0.3, cap  # a visible mid-air image at every angle
    size = sum(p.stat().st_size for p in root.iterdir())
    assert size < 3_000_000
    assert "python -m airr.synth" in (root / "README.md").read_text()


# --- the truth file's angles --------------------------------------------------------------------


def _compose_synth(repo_root, overrides):
    from hydra import compose, initialize_config_dir
    from omegaconf import OmegaConf

    with initialize_config_dir(config_dir=str(repo_root / "conf"), version_base="1.3"):
        return OmegaConf.to_object(compose(config_name="synth", overrides=overrides))


@pytest.mark.slow  # two synth runs (~15 s); the quick path keeps the truth files' checks
def test_app_renders_the_truth_files_angles(repo_root, tmp_path):
    """A truth at 0/15/30 degrees (not the default 0..40 by 10) renders 0/15/30 when
    angles_deg is not given, and only the given ones when it is."""
    from airr.synth import run

    (tmp_path / "truth.yaml").write_text(yaml.safe_dump({
        "c_mm": 0.4,
        "angles": [{"observation_angle_deg": x, "a": 1200 - 4 * x, "mu": 0.8} for x in (0, 15, 30)],
    }))
    tiny = ["spp=2", "texture_resolution=256", "scene.resolution=16", "distances_mm=[50]", "noise.bits=12"]
    cfg = _compose_synth(repo_root, ["truth_file=truth.yaml", "out=all", *tiny])
    assert cfg.angles_deg is None
    ds = run(cfg, cwd=tmp_path)
    assert ds.observation_angles() == [0.0, 15.0, 30.0]
    assert [t.observation_angle_deg for t in load_truth(tmp_path / "all" / "ground_truth.yaml").angles] == [0, 15, 30]
    some = run(_compose_synth(repo_root, ["truth_file=truth.yaml", "out=some", "angles_deg=[0,30]", *tiny]), cwd=tmp_path)
    assert some.observation_angles() == [0.0, 30.0]
    with pytest.raises(SynthError, match=r"ground truth has no entry at observation_angle_deg=10; it has: 0, 15, 30"):
        run(_compose_synth(repo_root, ["truth_file=truth.yaml", "out=bad", "angles_deg=[0,10]", *tiny]), cwd=tmp_path)
    assert not (tmp_path / "bad").exists()


def test_synthesize_without_angles_takes_the_truths(tmp_path):
    ds = synthesize(TRUTH, TINY.replace(resolution=16), [50], None, tmp_path / "ds", spp=2, texture_resolution=256)
    assert ds.observation_angles() == [0.0, 20.0, 30.0]
    no_zero = GroundTruth.from_mapping({"c_mm": 0.5, "angles": [{"observation_angle_deg": 20, "a": 1000, "mu": 0.8}]})
    with pytest.raises(SynthError, match=r"angles=\[20\.0\] must include 0"):
        synthesize(no_zero, TINY, [50], None, tmp_path / "ds2", spp=2, texture_resolution=256)


def test_the_largest_seed_keeps_every_render_seed_in_32_bits():
    """Dr.Jit takes render seeds as 32-bit unsigned ints: image i of seed s uses s * 1000 + i,
    its ghost that plus GHOST_SEED_OFFSET."""
    from airr.data.synth import MAX_SEED
    from airr.render.stray import GHOST_SEED_OFFSET

    assert MAX_SEED * 1000 + 999 + GHOST_SEED_OFFSET <= 2**32 - 1
    assert (MAX_SEED + 1) * 1000 + 999 + GHOST_SEED_OFFSET > 2**32 - 1
