"""The bundled real sessions (data/real/<session>/): labels, coverage and pitch of their datasets.

Each session holds a micro-mirror array plate's mid-air image, photographed at the lab's
floating-distance labels D in cm: a dataset's manifest must say ``device: mmap`` and give
L = 10 x D mm, every photo listed in ``inputs/captures.yaml`` must have edge captures, and
each capture's pitch must be the thin-lens pitch of its photo's EXIF focal length
(5.9833 um pixels at 300 mm). Fast: the datasets are read, nothing is ingested or rendered,
except in the slow test of the one photo whose square is given by hand (2024-09-08 L30_a30).
"""
from __future__ import annotations

import importlib.util
import json
import re
import shutil
from functools import lru_cache
from pathlib import Path

import numpy as np
import pytest
import yaml
from PIL import Image, ImageOps

from airr.data import load_dataset
from airr.data.camera import exif_focal_length_mm, pixel_pitch_mm
from airr.data.ingest import IngestError, ingest, load_captures

REPO = Path(__file__).resolve().parents[2]
REAL = REPO / "data/real"
#: every bundled session with a dataset (test_every_bundled_session_is_covered keeps it whole)
SESSIONS = ("uec-2024-09-06", "uec-2024-09-08", "uec-2024-09-11")
PIXEL_SIZE_MM = 0.0059833  # 35.9 mm / 6000 px
CAMERA_DISTANCE_MM = 300.0
NAME = re.compile(r"^L(?P<d>\d+)_a(?P<angle>-?\d+)(?:_[a-z]+)?$")  # L<D>_a<angle>[_b]


@lru_cache(maxsize=None)
def _dataset(session: str):
    return load_dataset(REAL / session / "dataset")


def _manifest(session: str) -> dict:
    return yaml.safe_load((REAL / session / "dataset/manifest.yaml").read_text())


def _label(stem: str) -> tuple[int, int]:
    """(D in cm, angle in degrees) from a photo's name."""
    m = NAME.match(stem)
    assert m, f"{stem!r} is not named L<D>_a<angle>"
    return int(m["d"]), int(m["angle"])


def _script():
    spec = importlib.util.spec_from_file_location("make_real_inputs", REPO / "scripts/make_real_inputs.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_every_bundled_session_is_covered():
    found = sorted(p.name for p in REAL.iterdir() if (p / "dataset/manifest.yaml").is_file())
    assert found == sorted(SESSIONS)


@pytest.mark.parametrize("session", SESSIONS)
def test_manifest_says_mmap(session: str):
    assert _manifest(session)["scene"]["device"] == "mmap"
    assert _dataset(session).scene.device == "mmap"
    assert _dataset(session).scene.camera_distance_mm == CAMERA_DISTANCE_MM


@pytest.mark.parametrize("session", SESSIONS)
def test_distances_are_ten_times_the_label(session: str):
    """L (mm) = 10 x D (cm) for every capture and every listed photo; the angle is the name's."""
    ds = _dataset(session)
    assert ds.captures
    for c in ds.captures:
        d_cm, angle = _label(c.shot)
        assert c.floating_distance_mm == pytest.approx(10.0 * d_cm), c
        assert c.observation_angle_deg == pytest.approx(angle), c
    for spec in load_captures(REAL / session / "inputs").images:
        d_cm, angle = _label(Path(spec.file).stem)
        assert spec.floating_distance_mm == pytest.approx(10.0 * d_cm), spec.file
        assert spec.observation_angle_deg == pytest.approx(angle), spec.file


@pytest.mark.parametrize("session", SESSIONS)
def test_every_listed_photo_has_edge_captures(session: str):
    listed = {Path(s.file).stem for s in load_captures(REAL / session / "inputs").images}
    shots = {c.shot for c in _dataset(session).captures}
    assert listed and shots == listed
    edges = {c.edge for c in _dataset(session).captures}
    assert edges <= {"top", "right", "bottom", "left"}


@pytest.mark.parametrize("session", SESSIONS)
def test_capture_pitch_is_the_thin_lens_pitch_of_its_exif_focal_length(session: str):
    inputs = REAL / session / "inputs"
    for c in _dataset(session).captures:
        f = exif_focal_length_mm(inputs / f"{c.shot}.jpg")
        assert f is not None, f"{c.shot}.jpg has no EXIF focal length"
        want = pixel_pitch_mm(PIXEL_SIZE_MM, CAMERA_DISTANCE_MM, f)
        assert c.pixel_pitch_mm == pytest.approx(want, rel=0.01), (c, f)


@pytest.mark.parametrize("session", SESSIONS)
def test_crops_are_the_scripts_and_centred_on_the_square(session: str):
    """The crop table names exactly the bundled crops, each 800 px square; the squares
    airr-ingest found are at the crops' centres (within 1 px; a square the mask cuts is
    found as a bay, whose outline is not the square's)."""
    table = _script().SESSIONS[session]
    inputs = REAL / session / "inputs"
    assert sorted(table) == sorted(p.name for p in inputs.glob("*.jpg"))
    for name in table:
        with Image.open(inputs / name) as im:
            assert im.size == (800, 800), name
    for rec in json.loads((REAL / session / "dataset/ingest.json").read_text())["images"]:
        if any("mask" in r["reason"] for r in rec["rejected"]):
            continue
        centre = np.mean(rec["square_corners"], axis=0)
        assert np.abs(centre - 400.0).max() < 1.0, (rec["file"], centre)


@pytest.mark.parametrize("orientation", range(1, 9))
def test_crop_box_follows_the_exif_orientation(orientation: int, tmp_path: Path):
    """make_real_inputs cuts the stored pixels that show the upright photo's window."""
    stored_box = _script().stored_box
    rng = np.random.default_rng(orientation)
    pixels = rng.integers(0, 256, (40, 60, 3), dtype=np.uint8)
    exif = Image.Exif()
    exif[0x0112] = orientation
    path = tmp_path / "photo.png"
    Image.fromarray(pixels).save(path, exif=exif.tobytes())
    window = (3, 7, 23, 34)  # x0, y0, x1, y1 in the upright photo
    with Image.open(path) as im:
        want = np.asarray(ImageOps.exif_transpose(im).crop(window))
        crop = im.crop(stored_box(window, orientation, im.size))
    crop.save(tmp_path / "crop.png", exif=exif.tobytes())
    with Image.open(tmp_path / "crop.png") as im:
        assert np.array_equal(np.asarray(ImageOps.exif_transpose(im)), want)


#: the one photo whose square is given by hand (its ghost light defeats the finder), and what
#: captures.yaml relaxes for it
HAND = ("uec-2024-09-08", "L30_a30.jpg")


def test_hand_settings_only_where_the_finder_cannot():
    """No photo of any session has its ROIs, its square or relaxed edge checks given by hand
    but L30_a30 of 2024-09-08 (its square, min_contrast 1.5, level_tolerance 0.4)."""
    by_hand = [(session, s.file) for session in SESSIONS for s in load_captures(REAL / session / "inputs").images
               if s.rois is not None or s.square_corners is not None or s.edge_checks]
    assert by_hand == [HAND]
    spec = {s.file: s for s in load_captures(REAL / HAND[0] / "inputs").images}[HAND[1]]
    assert spec.edge_checks == {"min_contrast": 1.5, "level_tolerance": 0.4}


def test_0908_30_degree_view_is_in_the_dataset_with_two_edges():
    """L30_a30 (30 deg, L = 300 mm): its right and bottom sides are edge captures, measured in
    the window rectified on the corners captures.yaml gives (as the other oblique views are,
    at the photo's pitch); the top (no edge under the ghost's gradient) and the left (its lit
    plateau far below the chart's) are rejected with their reasons. Its mean MTF (f <= 0.6)
    continues the session's fall with the angle at 300 mm."""
    session, file = HAND
    caps = [c for c in _dataset(session).captures if c.shot == Path(file).stem]
    assert sorted(c.edge for c in caps) == ["bottom", "right"]
    assert all(c.observation_angle_deg == 30 and c.floating_distance_mm == 300 for c in caps)
    assert all(c.image.shape == (128, 128) for c in caps)
    records = json.loads((REAL / session / "dataset/ingest.json").read_text())["images"]
    rec = {r["file"]: r for r in records}[file]
    spec = {s.file: s for s in load_captures(REAL / session / "inputs").images}[file]
    assert rec["square_corners"] == [list(c) for c in spec.square_corners]
    assert rec["rectified"] and rec["foreshortened"] == "vertical" and rec["edges"] == ["right", "bottom"]
    assert rec["edge_pitch_mm"] == pytest.approx([rec["pixel_pitch_mm"]] * 2)
    reasons = {r["edge"]: r["reason"] for r in rec["rejected"]}
    assert reasons["top"].startswith("the estimator refused it: airr.slanted_edge_mtf(): no edge found")
    assert reasons["left"].startswith("its bright plateau") and "(tolerance 0.4 of the range)" in reasons["left"]
    assert any(w.startswith("square_corners given in captures.yaml") for w in rec["warnings"])
    at_300 = sorted((r["observation_angle_deg"], r["mean_mtf_f06"]) for r in records if r["floating_distance_mm"] == 300)
    assert [a for a, _ in at_300] == [0, 5, 10, 15, 20, 25, 30]
    assert all(m1 > m2 for (_, m1), (_, m2) in zip(at_300, at_300[1:])), at_300


@pytest.mark.slow
def test_0908_30_degree_view_is_the_ingest_of_its_entry(tmp_path: Path):
    """Ingesting L30_a30 (beside L30_a0) from the bundled crop gives the committed edge crops
    bit for bit and its committed record. Without its min_contrast the right side is refused
    on its contrast (1.6x); without its level_tolerance both sides are, on their plateaus, and
    the photo fails: as captures.yaml says."""
    session, file = HAND
    inputs = REAL / session / "inputs"
    doc = yaml.safe_load((inputs / "captures.yaml").read_text())
    doc["images"] = [e for e in doc["images"] if e["file"] in ("L30_a0.jpg", file)]
    d = tmp_path / "in"
    d.mkdir()
    for e in doc["images"]:
        shutil.copy(inputs / e["file"], d / e["file"])
    (d / "captures.yaml").write_text(yaml.safe_dump(doc, sort_keys=False))
    rec = ingest(d, tmp_path / "ds").images[1]
    committed = {r["file"]: r for r in json.loads((REAL / session / "dataset/ingest.json").read_text())["images"]}
    assert rec == committed[file]
    for edge in rec["edges"]:
        name = f"{Path(file).stem}_{edge}.png"
        assert (tmp_path / "ds" / name).read_bytes() == (REAL / session / "dataset" / name).read_bytes(), name
    entry = doc["images"][1]

    def without(key: str) -> None:
        (d / "captures.yaml").write_text(yaml.safe_dump(
            {**doc, "images": [doc["images"][0], {k: v for k, v in entry.items() if k != key}]}, sort_keys=False))

    without("min_contrast")  # the bottom's contrast is 2.10: only the right side goes
    rec = ingest(d, tmp_path / "a").images[1]
    assert rec["edges"] == ["bottom"]
    assert re.fullmatch(r"contrast 1\.6\d < 2", {r["edge"]: r["reason"] for r in rec["rejected"]}["right"])
    without("level_tolerance")
    with pytest.raises(IngestError, match=r"images\[1\] \(file 'L30_a30\.jpg'\): no edge of the chart square "
                                          r"passed the checks: .*right edge: its dark plateau .* \(tolerance 0\.25 of the "
                                          r"range\); bottom edge: its bright plateau .* \(tolerance 0\.25 of the range\)"):
        ingest(d, tmp_path / "b")
