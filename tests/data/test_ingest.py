"""airr-ingest: the bundled real inputs end to end, and one clear line for each bad input."""
from __future__ import annotations

import json
import shutil
import subprocess
import sys
from pathlib import Path

import cv2
import numpy as np
import pytest
import yaml

from airr.data import load_dataset
from airr.data.camera import TONE_CURVE_WARNING, pixel_pitch_mm, read_camera_image
from airr.data.ingest import IngestError, ingest, load_captures

REPO = Path(__file__).resolve().parents[2]
INPUTS = REPO / "data/real/uec-2024-09-06/inputs"


def _cli(*args: str, cwd: Path) -> subprocess.CompletedProcess:
    env = {"PYTHONPATH": str(REPO), "PATH": "/usr/bin:/bin"}
    import os

    env = {**os.environ, **env}
    return subprocess.run([sys.executable, "-m", "airr.ingest", *args], cwd=cwd, capture_output=True,
                          text=True, env=env, timeout=300)


@pytest.fixture
def small_inputs(tmp_path: Path) -> Path:
    """Three of the bundled photos (one whose square the torn mask cuts) and a captures.yaml for them."""
    d = tmp_path / "in"
    d.mkdir()
    doc = yaml.safe_load((INPUTS / "captures.yaml").read_text())
    keep = [e for e in doc["images"] if e["file"] in ("L15_a0.jpg", "L30_a5.jpg", "L30_a10.jpg")]
    doc["images"] = keep
    for e in keep:
        shutil.copy(INPUTS / e["file"], d / e["file"])
    (d / "captures.yaml").write_text(yaml.safe_dump(doc, sort_keys=False))
    return d


@pytest.mark.slow
def test_bundled_inputs_ingest_and_load(tmp_path: Path):
    out = tmp_path / "ds"
    proc = _cli(f"in={INPUTS}", f"out={out}", cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    assert TONE_CURVE_WARNING in proc.stdout  # the log says the JPEG tone curve is assumed sRGB
    ds = load_dataset(out)
    # 9 photos with 4 edges each + L30_a10, whose square the mask cuts: its left side is the
    # mask's and its right side under 1 degree, so top and bottom are measured
    assert len(ds.captures) == 38
    assert {c.shot for c in ds.captures} == {p.stem for p in INPUTS.glob("*.jpg")}
    assert all(c.image.shape == (128, 128) for c in ds.captures)
    assert all(c.mean_mtf_stderr is not None and c.mean_mtf_stderr > 0 for c in ds.captures)
    rec = json.loads((out / "ingest.json").read_text())["images"]
    assert len(rec) == 10 and (out / "contact_sheet.png").is_file()
    by = {r["file"]: r for r in rec}
    assert by["L30_a5.jpg"]["rectified"] and not by["L15_a0.jpg"]["rectified"]
    for r in rec:
        assert len(r["rois"]) == len(r["edge_angles_deg"]) == len(r["edges"])
        assert r["pixel_pitch_mm"] == pytest.approx(pixel_pitch_mm(0.0059833, 300, 35.0), rel=1e-6)
        assert 0.2 < r["mean_mtf"] < 0.7 and 0 < r["mean_mtf_stderr"] < 0.05
        assert TONE_CURVE_WARNING in r["warnings"]
    # the committed dataset is this command's output (bit for bit here; 1e-4 leaves room for
    # another JPEG decoder's rounding, far below the edges' spread of 0.007-0.024)
    committed = json.loads((REPO / "data/real/uec-2024-09-06/dataset/ingest.json").read_text())["images"]
    assert [a["file"] for a in committed] == [b["file"] for b in rec]
    for a, b in zip(committed, rec):
        assert a["mean_mtf"] == pytest.approx(b["mean_mtf"], abs=1e-4)


@pytest.mark.slow
def test_small_ingest_writes_loadable_dataset(small_inputs: Path, tmp_path: Path):
    res = ingest(small_inputs, tmp_path / "ds")
    assert res.n_edges == 4 + 4 + 2
    ds = load_dataset(tmp_path / "ds")
    assert len(ds.midair(angle=0)) == 4 and len(ds.midair(angle=10)) == 2
    rec = {r["file"]: r for r in res.images}["L30_a10.jpg"]
    assert rec["edges"] == ["top", "bottom"] and not rec["rectified"] and rec["square_corners"] is not None
    assert [r["edge"] for r in rec["rejected"]] == ["right", "left"]
    assert any("the mask cuts the chart square: not rectified" in w for w in rec["warnings"])


@pytest.mark.slow
def test_given_rois_are_measured_as_given(small_inputs: Path, tmp_path: Path):
    """ROIs in captures.yaml override the finder: L30_a10's top and bottom edges by hand
    (unrectified, as the finder's cut square is) measure what the finder's ROIs measure
    there within the edge's own variation along the side."""
    doc = _doc(small_inputs)
    doc["images"] = [e for e in doc["images"] if e["file"] in ("L15_a0.jpg", "L30_a10.jpg")]  # a 0 deg one too
    doc["images"][1]["roi"] = [[380, 128, 128, 128], [385, 544, 128, 128]]
    _write(small_inputs, doc)
    res = ingest(small_inputs, tmp_path / "ds")
    rec = res.images[1]
    assert rec["edges"] == ["roi0", "roi1"] and rec["square_corners"] is None
    assert any(w.startswith("given ROIs on an oblique capture") for w in rec["warnings"])
    assert rec["edge_mean_mtf"] == pytest.approx([0.2806, 0.3673], abs=0.002)


def _write(d: Path, doc: dict) -> None:
    (d / "captures.yaml").write_text(yaml.safe_dump(doc, sort_keys=False))


def _doc(small_inputs: Path) -> dict:
    return yaml.safe_load((small_inputs / "captures.yaml").read_text())


@pytest.mark.parametrize(
    "change, message",
    [
        (lambda d: d["images"][0].update(file="missing.jpg"), r"images\[0\]: file 'missing.jpg' does not exist"),
        (lambda d: d.update(encoding="log"), r"encoding='log' is unknown; allowed: srgb, linear, raw"),
        (lambda d: d["camera"].update(focal_lenght_mm=35), r"camera: unknown key 'focal_lenght_mm' \(did you mean 'focal_length_mm'\?\)"),
        (lambda d: d["camera"].update(distance_mm="far"), r"camera: distance_mm='far' must be None or a finite number > 0 \(mm\)$"),
        (lambda d: d["images"][0].update(observation_angle_deg=True),
         r"images\[0\] \(file 'L15_a0.jpg'\): observation_angle_deg=True must be a finite number >= -40 and <= 40 \(degrees\)$"),
        (lambda d: d["images"][0].update(kind="direct"), r"images\[0\] \(file 'L15_a0.jpg'\): kind='direct' is unknown"),
        (lambda d: d["camera"].update(sensor_width_mm=35.9),
         r"images\[0\] \(file 'L15_a0.jpg'\): camera.sensor_width_mm=35.9 / 800 px = 0.044875 mm contradicts camera.pixel_size_mm"),
        (lambda d: d["chart"].update(square_side_mm=10.0),
         r"images\[0\] \(file 'L15_a0.jpg'\): chart.square_side_mm=10 gives a pitch of .* more than 5% apart"),
    ],
)
def test_bad_input_is_one_line_and_writes_nothing(small_inputs: Path, tmp_path: Path, change, message):
    doc = _doc(small_inputs)
    doc["images"] = doc["images"][:1]
    change(doc)
    _write(small_inputs, doc)
    out = tmp_path / "out"
    with pytest.raises(IngestError, match=r"^airr\.data\.ingest\(\): .*" + message) as info:
        ingest(small_inputs, out)
    assert "\n" not in str(info.value)
    assert not out.exists() and not list(tmp_path.glob(".out.*"))


@pytest.mark.slow
def test_photo_without_square_is_one_line(small_inputs: Path, tmp_path: Path):
    doc = _doc(small_inputs)
    img = np.full((400, 400, 3), 3, np.uint8)  # a lit chart with no square inside it
    img[60:340, 80:330] = 200
    cv2.imwrite(str(small_inputs / "blank.jpg"), img)
    doc["images"] = [{"file": "blank.jpg", "kind": "midair", "floating_distance_mm": 10, "observation_angle_deg": 0}]
    doc["camera"]["focal_length_mm"] = 35
    _write(small_inputs, doc)
    proc = _cli(f"in={small_inputs}", f"out={tmp_path / 'out'}", cwd=tmp_path)
    assert proc.returncode == 2
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and "blank.jpg" in lines[0] and "no chart square found" in lines[0]
    assert not (tmp_path / "out").exists()


def test_cli_typo_and_missing_input(tmp_path: Path, capsys, monkeypatch):
    """In process (the subprocess runs are the slow tests above): exit 2 and one line."""
    from airr.ingest import main

    monkeypatch.chdir(tmp_path)
    for argv, text in ((["in=x", "out=y", "roi_size=64"], "Key 'roi_size' not in 'IngestConfig'"),
                       (["in=nothere", "out=y"], "input folder '" + str(tmp_path / "nothere") + "' does not exist"),
                       (["in=x", "out=y", "overwrite=maybe"], "Value 'maybe' is not a valid bool")):
        with pytest.raises(SystemExit) as info:
            main(argv)
        err = capsys.readouterr().err.strip().splitlines()
        assert info.value.code == 2 and len(err) == 1 and err[0].startswith("airr-ingest: ") and text in err[0], err
    assert not (tmp_path / "y").exists()


def test_captures_schema_checks_types(small_inputs: Path):
    doc = _doc(small_inputs)
    doc["images"][0]["roi"] = [1, 2, 3]
    _write(small_inputs, doc)
    with pytest.raises(IngestError, match=r"roi=\[1, 2, 3\] must be \[x, y, w, h\]"):
        load_captures(small_inputs)


def test_pitch_relation():
    # 35 mm lens, 300 mm away, 5.983 um pixels: 0.0453 mm at the image plane
    assert pixel_pitch_mm(35.9 / 6000, 300, 35) == pytest.approx(35.9 / 6000 * 265 / 35)
    with pytest.raises(ValueError, match=r"distance_mm=30 must exceed focal_length_mm=35"):
        pixel_pitch_mm(0.006, 30, 35)


def _write_ramp_dng(path: Path, w: int = 96, h: int = 64) -> np.ndarray:
    """A 12-bit RGGB DNG of a horizontal ramp (the same in every channel); returns the ramp."""
    from pidng.core import RAW2DNG, DNGTags, Tag
    from pidng.defs import CalibrationIlluminant, CFAPattern, DNGVersion, Orientation, PhotometricInterpretation

    ramp = np.linspace(200, 3800, w)
    t = DNGTags()
    for tag, value in (
        (Tag.ImageWidth, w), (Tag.ImageLength, h), (Tag.TileWidth, w), (Tag.TileLength, h),
        (Tag.Orientation, Orientation.Horizontal),
        (Tag.PhotometricInterpretation, PhotometricInterpretation.Color_Filter_Array),
        (Tag.SamplesPerPixel, 1), (Tag.BitsPerSample, 12), (Tag.CFARepeatPatternDim, [2, 2]),
        (Tag.CFAPattern, CFAPattern.RGGB), (Tag.BlackLevel, 0), (Tag.WhiteLevel, 4095),
        (Tag.ColorMatrix1, [[1, 1], [0, 1], [0, 1], [0, 1], [1, 1], [0, 1], [0, 1], [0, 1], [1, 1]]),
        (Tag.CalibrationIlluminant1, CalibrationIlluminant.D65), (Tag.AsShotNeutral, [[1, 1], [1, 1], [1, 1]]),
        (Tag.DNGVersion, DNGVersion.V1_4), (Tag.DNGBackwardVersion, DNGVersion.V1_2),
    ):
        t.set(tag, value)
    r = RAW2DNG()
    r.options(t, path="", compress=False)
    r.convert(np.tile(ramp, (h, 1)).astype(np.uint16), filename=str(path.with_suffix("")))
    return ramp


def test_raw_reads_linear(tmp_path: Path):
    """rawpy's decoding (gamma 1, no auto brightness, camera white balance, 16 bit) is linear:
    a DNG of a 12-bit ramp comes back as a straight line (residual < 0.2 % of full scale;
    LibRaw's demosaic and colour steps at the ramp's ends are cut off)."""
    pytest.importorskip("rawpy", reason="rawpy not installed")
    pytest.importorskip("pidng", reason="pidng (the DNG writer this test uses) not installed")
    dng = tmp_path / "ramp.dng"
    ramp = _write_ramp_dng(dng)
    cam = read_camera_image(dng, "raw")
    assert cam.image.shape == (64, 96) and cam.warnings == ()
    x, y = ramp[4:-4], cam.image[32, 4:-4].astype(float)
    fit = np.polyfit(x, y, 1)
    assert np.max(np.abs(np.polyval(fit, x) - y)) < 2e-3 * y.max()
    assert fit[0] > 0
    fake = tmp_path / "x.dng"
    fake.write_bytes(b"not a raw file")
    with pytest.raises(ValueError, match=r"x.dng' cannot be read as a RAW file"):
        read_camera_image(fake, "raw")


def test_square_side_calibrates_the_pitch(small_inputs: Path, tmp_path: Path):
    doc = _doc(small_inputs)
    doc["images"] = doc["images"][:1]  # L15_a0: its square is 400.5 px
    doc["chart"]["square_side_mm"] = 18.0  # 0.0449 mm/px, 0.9 % from the camera's 0.0453
    _write(small_inputs, doc)
    res = ingest(small_inputs, tmp_path / "ds")
    rec = res.images[0]
    assert rec["pixel_pitch_from"].startswith("chart.square_side_mm / ")
    assert rec["pixel_pitch_mm"] == pytest.approx(18.0 / rec["square_side_px"])
    assert rec["pixel_pitch_mm"] == pytest.approx(0.04494, rel=2e-3)
