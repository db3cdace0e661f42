"""airr-ingest on oblique views foreshortened along either axis of the upright photo: the
axis from captures.yaml or the square's shape, the pitch on the edges it crosses, squares
seen level, squares given by hand (square_corners) with the edge checks they may relax
(min_contrast, level_tolerance), and the bundled 2024-09-08 oblique crops."""
from __future__ import annotations

import json
import math
from pathlib import Path

import cv2
import numpy as np
import pytest
import yaml

from airr.data import load_dataset
from airr.data.ingest import EDGE_CHECKS, IngestError, ingest, load_captures, square_aspect
from airr.mtf.chart import chart_square_at
from airr.mtf.chart import find_chart_square
from tests.data.photos import DARK, LIT, SIGMA_PX, SURROUND, _apply, _inside, _rect, write_jpeg

REPO = Path(__file__).resolve().parents[2]
SESSION = REPO / "data/real/uec-2024-09-08"
FOCAL_MM, DISTANCE_MM = 35.0, 300.0
SIZE_PX, FOCAL_PX = (560, 390), 1700.0  # a square of ~79 px: fast enough for every run
ROI_PX = 32
#: the pitch captures.yaml gives these photos: (35 / 1700) mm pixels, 35 mm at 300 mm
PITCH_MM = FOCAL_MM / FOCAL_PX * (DISTANCE_MM - FOCAL_MM) / FOCAL_MM


def tilt_homography(view_deg: float, axis: str) -> np.ndarray:
    """Chart plane (mm) -> photo pixels for a pinhole camera at DISTANCE_MM turned by
    ``view_deg`` about the chart's horizontal (x) axis (``axis="horizontal"``: the square is
    foreshortened vertically) or its vertical (y) axis."""
    a = math.radians(view_deg)
    if axis == "horizontal":
        r1, r2 = np.array([1.0, 0, 0]), np.array([0, math.cos(a), -math.sin(a)])
    else:
        r1, r2 = np.array([math.cos(a), 0, -math.sin(a)]), np.array([0, 1.0, 0])
    k = np.array([[FOCAL_PX, 0, 0.5 * SIZE_PX[0]], [0, FOCAL_PX, 0.45 * SIZE_PX[1]], [0, 0, 1.0]])
    return k @ np.c_[r1, r2, [0, 0, DISTANCE_MM]]


def tilted_photo(view_deg: float, *, axis: str = "horizontal", square_angle_deg: float = 5.0,
                 supersample: int = 2, seed: int = 0, dark: float = DARK) -> tuple[np.ndarray, np.ndarray]:
    """``(upright linear photo, the square's corners in it)``: a lit chart with a 14 mm dark
    square (level ``dark``) turned by ``square_angle_deg`` inside the unlit surround, seen through
    :func:`tilt_homography`, ``supersample`` x supersampled, blurred by SIGMA_PX in the photo,
    a little noise. A near-level edge needs more sub-samples: with 2 its rendered position
    jumps by half a pixel every 1 / (2 tan(angle)) rows, which the estimator sees as blur."""
    w, h = SIZE_PX
    hom = tilt_homography(view_deg, axis)
    ss = supersample
    ys, xs = np.mgrid[0 : ss * h, 0 : ss * w].astype(np.float64)
    p = np.stack([(xs.ravel() + 0.5) / ss - 0.5, (ys.ravel() + 0.5) / ss - 0.5, np.ones(xs.size)])
    q = np.linalg.inv(hom) @ p
    cx, cy = (q[0] / q[2]).reshape(xs.shape), (q[1] / q[2]).reshape(xs.shape)
    val = np.full(xs.shape, SURROUND)
    val[_inside(_rect(-24, -17, 22, 17), cx, cy)] = LIT
    a = math.radians(square_angle_deg)
    rot = np.array([[math.cos(a), -math.sin(a)], [math.sin(a), math.cos(a)]])
    sq = (np.array([[-0.5, -0.5], [0.5, -0.5], [0.5, 0.5], [-0.5, 0.5]]) * 14.0) @ rot.T
    val[_inside(sq, cx, cy)] = dark
    img = cv2.GaussianBlur(cv2.resize(val, (w, h), interpolation=cv2.INTER_AREA), (0, 0), SIGMA_PX)
    img = np.clip(img + np.random.default_rng(seed).normal(0, 3e-4, img.shape), 0, 1)
    return img, _apply(hom, sq)


def blur_mean_mtf(sigma_px: float) -> float:
    """Mean over 0 < f <= 1 lp/mm of a Gaussian blur of ``sigma_px`` and the pixel's box at
    PITCH_MM: what the estimator should give an edge of these photos."""
    fp = np.linspace(0.0, 1.0, 2001) * PITCH_MM
    return float(np.mean(np.exp(-2 * math.pi**2 * sigma_px**2 * fp**2) * np.sinc(fp)))


def _folder(d: Path, photos: list[tuple[str, float, dict]], camera: dict | None = None) -> Path:
    """captures.yaml for (file, observation angle, extra keys of the entry)."""
    d.mkdir(parents=True, exist_ok=True)
    doc = {
        "camera": {"pixel_size_mm": FOCAL_MM / FOCAL_PX, "distance_mm": DISTANCE_MM, **(camera or {})},
        "images": [{"file": f, "kind": "midair", "floating_distance_mm": 50.0, "observation_angle_deg": a, **extra}
                   for f, a, extra in photos],
    }
    (d / "captures.yaml").write_text(yaml.safe_dump(doc, sort_keys=False))
    return d


def _level_photos(d: Path, view_deg: float, orientation: int = 1, **kw) -> np.ndarray:
    """Write v0.jpg (0 deg, a dataset needs one) and v.jpg (tilted, stored as ``orientation``
    says); returns v.jpg's true corners."""
    write_jpeg(d / "v0.jpg", tilted_photo(0.0, **kw)[0], focal_length_mm=FOCAL_MM)
    img, corners = tilted_photo(view_deg, **kw)
    write_jpeg(d / "v.jpg", img, orientation=orientation, focal_length_mm=FOCAL_MM)
    return corners


def _side_truth(corners: np.ndarray) -> tuple[float, float]:
    """(mean length of the near-horizontal sides, of the near-vertical ones) in photo px."""
    s = np.linalg.norm(corners - np.roll(corners, -1, axis=0), axis=1)
    return 0.5 * (s[0] + s[2]), 0.5 * (s[1] + s[3])


@pytest.mark.parametrize("orientation", [1, 8])
def test_tilt_about_the_horizontal_axis_is_found_from_the_square(tmp_path: Path, orientation: int):
    """A 30 degree view about the chart's horizontal axis (the square 13 % shorter than wide),
    stored upright or turned (EXIF 8, where the stored pixels are foreshortened along their
    rows). With no setting the axis comes from the upright square's shape: vertical. The
    rectified square keeps the horizontal sides' length (not the foreshortened vertical
    ones': 13 % shorter), all four edges are measured at the photo's pitch, and the
    near-vertical edges (whose normal is not foreshortened) have the 0 degree photo's MTF."""
    d = _folder(tmp_path / "in", [("v0.jpg", 0.0, {}), ("v.jpg", 30.0, {})])
    corners = _level_photos(d, 30.0, orientation)
    width, height = _side_truth(corners)
    assert height / width == pytest.approx(math.cos(math.radians(30)), abs=0.01)
    res = ingest(d, tmp_path / "out", roi_size_px=ROI_PX)
    ref, rec = res.images
    assert rec["exif_orientation"] == orientation
    assert rec["foreshortened"] == "vertical" and rec["foreshortened_from"].startswith("the square's shape")
    assert rec["square_aspect"] == pytest.approx(height / width, abs=0.005)
    assert np.abs(np.asarray(rec["square_corners"]) - corners).max() < 0.25
    assert rec["rectified"] and rec["edges"] == ["top", "right", "bottom", "left"], rec["rejected"]
    assert rec["square_side_px"] == pytest.approx(width, rel=0.01)
    assert rec["edge_pitch_mm"] == pytest.approx([PITCH_MM] * 4)
    m = dict(zip(rec["edges"], rec["edge_mean_mtf"]))
    assert all(v == pytest.approx(blur_mean_mtf(SIGMA_PX), abs=0.015) for v in ref["edge_mean_mtf"])
    assert m["left"] == pytest.approx(blur_mean_mtf(SIGMA_PX), abs=0.015)
    assert m["right"] == pytest.approx(blur_mean_mtf(SIGMA_PX), abs=0.015)
    # across the horizontal edges the rectification stretches the photo's blur by 1 / cos(30)
    # (0.058 less; the wrong axis would give them the photo's blur and sharpen the others)
    wide = SIGMA_PX / math.cos(math.radians(30))
    assert m["top"] == pytest.approx(blur_mean_mtf(wide), abs=0.015)
    assert m["bottom"] == pytest.approx(blur_mean_mtf(wide), abs=0.015)


def test_the_setting_decides_where_the_shape_cannot(tmp_path: Path):
    """At 5 degrees the square is 0.4 % shorter: no shape tells the axis. captures.yaml's
    camera.foreshortened (the session's) is used, an image's own setting overrides it, and
    with neither the axis is assumed horizontal with a warning naming the setting. The
    rectified side follows the axis: the horizontal sides' length for vertical."""
    photos = [("v0.jpg", 0.0, {}), ("v.jpg", 5.0, {}), ("w.jpg", 5.0, {"foreshortened": "horizontal"}),
              ("x.jpg", 5.0, {"foreshortened": "auto"})]
    d = _folder(tmp_path / "in", photos, camera={"foreshortened": "vertical"})
    _level_photos(d, 5.0)
    for name in ("w.jpg", "x.jpg"):
        (d / name).write_bytes((d / "v.jpg").read_bytes())
    by = {r["file"]: r for r in ingest(d, tmp_path / "out", roi_size_px=ROI_PX).images}
    assert by["v0.jpg"]["foreshortened"] is None and not by["v0.jpg"]["rectified"]
    assert (by["v.jpg"]["foreshortened"], by["v.jpg"]["foreshortened_from"]) == ("vertical", "camera.foreshortened")
    assert (by["w.jpg"]["foreshortened"], by["w.jpg"]["foreshortened_from"]) == ("horizontal", "foreshortened")
    assert by["x.jpg"]["foreshortened"] == "horizontal" and by["x.jpg"]["foreshortened_from"].startswith("assumed")
    assert any(w.startswith("foreshortened axis assumed horizontal") and "set foreshortened:" in w
               for w in by["x.jpg"]["warnings"])
    assert not any("assumed" in w for w in by["v.jpg"]["warnings"])
    # the side kept: the horizontal sides' (v) or the vertical sides' (w), 0.4 % shorter
    assert by["v.jpg"]["square_side_px"] > by["w.jpg"]["square_side_px"] + 0.15


def test_a_setting_the_shape_contradicts_is_warned_about(tmp_path: Path):
    """foreshortened: horizontal on a 30 degree view about the horizontal axis: used as given
    (the square's side then the foreshortened height), with a warning that the square looks
    foreshortened vertically."""
    d = _folder(tmp_path / "in", [("v0.jpg", 0.0, {}), ("v.jpg", 30.0, {"foreshortened": "horizontal"})])
    corners = _level_photos(d, 30.0)
    rec = ingest(d, tmp_path / "out", roi_size_px=ROI_PX).images[1]
    assert rec["foreshortened"] == "horizontal"
    assert any("it looks foreshortened vertically" in w for w in rec["warnings"]), rec["warnings"]
    assert rec["square_side_px"] == pytest.approx(_side_truth(corners)[1], rel=0.01)


@pytest.mark.parametrize("axis, tilted", [("vertical", "horizontal"), ("horizontal", "vertical")])
def test_given_rois_get_the_long_pitch_across_the_foreshortened_axis(tmp_path: Path, axis: str, tilted: str):
    """Unrectified (ROIs given by hand), the pitch pitch / cos(angle) goes to the edges whose
    normal lies along the foreshortened axis: the near-horizontal ones for a view turned about
    the horizontal axis, the near-vertical ones for a view turned about the vertical axis."""
    view = 30.0
    d = _folder(tmp_path / "in", [("v0.jpg", 0.0, {}), ("v.jpg", view, {"foreshortened": axis})])
    kw = {"axis": tilted}
    write_jpeg(d / "v0.jpg", tilted_photo(0.0, **kw)[0], focal_length_mm=FOCAL_MM)
    img, c = tilted_photo(view, **kw)
    write_jpeg(d / "v.jpg", img, focal_length_mm=FOCAL_MM)
    rois = []
    for k in (0, 1):  # the top and the right side
        m = 0.5 * (c[k] + c[(k + 1) % 4])
        rois.append([int(round(m[0] - ROI_PX / 2)), int(round(m[1] - ROI_PX / 2)), ROI_PX, ROI_PX])
    doc = yaml.safe_load((d / "captures.yaml").read_text())
    doc["images"][1]["roi"] = rois
    (d / "captures.yaml").write_text(yaml.safe_dump(doc, sort_keys=False))
    rec = ingest(d, tmp_path / "out", roi_size_px=ROI_PX).images[1]
    long = PITCH_MM / math.cos(math.radians(view))
    want = [long, PITCH_MM] if axis == "vertical" else [PITCH_MM, long]  # top, right
    assert rec["edge_pitch_mm"] == pytest.approx(want)
    assert rec["foreshortened"] == axis
    crossed = "near-horizontal" if axis == "vertical" else "near-vertical"
    assert any(w.startswith(f"given ROIs on an oblique capture: not rectified; {crossed} edges use the {axis} pitch")
               for w in rec["warnings"])
    # the photo's blur (the same in px both ways) is 1 / cos(30) wider in mm across the
    # foreshortened edge, so at its own pitch that edge is the softer one; at the photo's
    # pitch both would measure alike
    fore, other = (rec["edge_mean_mtf"][0], rec["edge_mean_mtf"][1]) if axis == "vertical" else \
        (rec["edge_mean_mtf"][1], rec["edge_mean_mtf"][0])
    assert 0.02 < other - fore < 0.12, rec["edge_mean_mtf"]


def test_a_level_square_is_rectified_onto_a_turned_one(tmp_path: Path):
    """A square at 0.3 degrees seen at 20 degrees about the horizontal axis: rectified onto a
    square of its own rotation, every side would be under the estimator's 1 degree. It is
    rectified onto a square turned by 5 degrees instead, and all four sides are measured with
    the blur they have in the image plane: the photo's across the near-vertical sides, 1 /
    cos(20) wider across the near-horizontal ones. Within 0.025: the resampling reads a level
    edge at one phase of the photo's pixels, so the bicubic kernel's error there does not
    average out (+0.003 to +0.021 here, at 0.156 mm pixels, where 1 lp/mm is 0.156 cycles/px;
    rectified along the wrong axis every side is 0.03-0.05 above its truth)."""
    d = _folder(tmp_path / "in", [("v0.jpg", 0.0, {}), ("v.jpg", 20.0, {})])
    write_jpeg(d / "v0.jpg", tilted_photo(0.0)[0], focal_length_mm=FOCAL_MM)  # a slanted square at 0 deg
    write_jpeg(d / "v.jpg", tilted_photo(20.0, square_angle_deg=0.3, supersample=4)[0], focal_length_mm=FOCAL_MM)
    rec = ingest(d, tmp_path / "out", roi_size_px=ROI_PX).images[1]
    assert rec["rectified"] and rec["foreshortened"] == "vertical"
    assert rec["rectified_rotation_deg"] == pytest.approx(5.0)
    assert rec["edges"] == ["top", "right", "bottom", "left"], rec["rejected"]
    assert all(4.0 < abs(a) < 6.0 for a in rec["edge_angles_deg"]), rec["edge_angles_deg"]
    assert any("rectified onto a square turned by 5.0 deg" in w for w in rec["warnings"])
    m = dict(zip(rec["edges"], rec["edge_mean_mtf"]))
    wide = SIGMA_PX / math.cos(math.radians(20))
    for name, sigma in (("left", SIGMA_PX), ("right", SIGMA_PX), ("top", wide), ("bottom", wide)):
        assert m[name] == pytest.approx(blur_mean_mtf(sigma), abs=0.025), (name, m)


def test_a_level_square_at_zero_degrees_is_still_refused(tmp_path: Path):
    """0-degree photos are measured unwarped, so a level square there still fails with the
    estimator's reason per edge (the turn is for rectified views only)."""
    d = _folder(tmp_path / "in", [("v0.jpg", 0.0, {})])
    write_jpeg(d / "v0.jpg", tilted_photo(0.0, square_angle_deg=0.3)[0], focal_length_mm=FOCAL_MM)
    with pytest.raises(IngestError, match=r"no edge of the chart square passed the checks: top edge: edge angle"):
        ingest(d, tmp_path / "out", roi_size_px=ROI_PX)


def test_a_bad_foreshortened_value_is_one_line(tmp_path: Path):
    d = _folder(tmp_path / "in", [("v0.jpg", 0.0, {"foreshortened": "sideways"})])
    with pytest.raises(IngestError, match=r"^airr\.data\.ingest\(\): .*images\[0\] \(file 'v0\.jpg'\): "
                                          r"foreshortened='sideways' is unknown; allowed: auto, horizontal, vertical"):
        load_captures(d)
    d = _folder(tmp_path / "in2", [("v0.jpg", 0.0, {})], camera={"foreshortened": 1})
    with pytest.raises(IngestError, match=r"camera: foreshortened=1 is unknown") as info:
        ingest(d, tmp_path / "out")
    assert "\n" not in str(info.value) and not (tmp_path / "out").exists()


def test_square_aspect_ignores_the_squares_own_rotation():
    """height / width along the photo's axes of a square turned by 0-30 degrees and then
    shortened vertically by 0.8: 0.8 at every turn (the sides' lengths alone would say
    0.80 at 0 degrees and 0.91 at 30)."""
    for turn in (0.0, 10.0, 30.0):
        a = math.radians(turn)
        rot = np.array([[math.cos(a), -math.sin(a)], [math.sin(a), math.cos(a)]])
        sq = (np.array([[-1, -1], [1, -1], [1, 1], [-1, 1]], float) @ rot.T) * [1.0, 0.8]
        assert square_aspect(sq) == pytest.approx(0.8, abs=1e-9)


@pytest.mark.slow
def test_bundled_0908_oblique_crops_are_measured(tmp_path: Path):
    """The 2024-09-08 crops as listed: every listed photo gives edge captures, every oblique
    one rectified with captures.yaml's vertical axis (the shape agrees where it is clear:
    no warning of a contradiction), and the committed dataset is this output."""
    inputs = SESSION / "inputs"
    res = ingest(inputs, tmp_path / "ds")
    listed = [Path(s.file).stem for s in load_captures(inputs).images]
    assert {c.shot for c in load_dataset(tmp_path / "ds").captures} == set(listed)
    oblique = [r for r in res.images if r["observation_angle_deg"] != 0]
    assert [Path(r["file"]).stem for r in oblique] == [n for n in listed if not n.endswith("_a0")]
    assert len(oblique) >= 5
    for r in oblique:
        assert r["rectified"] and r["foreshortened"] == "vertical", r["file"]
        assert not any("looks foreshortened" in w for w in r["warnings"]), r["file"]
        # L30_a30, whose square is given by hand: its top and left stay rejected (ghost light)
        assert len(r["edges"]) >= (2 if r["file"] == "L30_a30.jpg" else 3), r["file"]
        assert r["edge_pitch_mm"] == pytest.approx([r["pixel_pitch_mm"]] * len(r["edges"]))
    committed = json.loads((SESSION / "dataset/ingest.json").read_text())["images"]
    assert [a["file"] for a in committed] == [b["file"] for b in res.images]
    for a, b in zip(committed, res.images):
        assert a["mean_mtf"] == pytest.approx(b["mean_mtf"], abs=1e-4), a["file"]


# --- squares given by hand -----------------------------------------------------------------------


def _hand_photo(d: Path, *, dark: float) -> np.ndarray:
    """v0.jpg (0 deg) and v.jpg (30 deg about the horizontal axis, its square at ``dark``
    against the chart's LIT); returns v.jpg's true corners, which the tests give by hand."""
    write_jpeg(d / "v0.jpg", tilted_photo(0.0)[0], focal_length_mm=FOCAL_MM)
    img, corners = tilted_photo(30.0, dark=dark)
    write_jpeg(d / "v.jpg", img, focal_length_mm=FOCAL_MM)
    return corners


def _hand(corners: np.ndarray, **checks) -> dict:
    return {"square_corners": np.round(corners, 2).tolist(), **checks}


def test_a_given_square_is_placed_as_the_finder_places_a_found_one():
    """chart_square_at on a found square's corners gives the finder's ROIs, sides, angles,
    orientations and levels (straightness aside: a given side is a line), in a photo and in
    its rectified window, so that a square given by hand is measured as a found one."""
    img, _ = tilted_photo(20.0)
    for roi in (ROI_PX, 1000):  # the wanted size, and one cut to 60 % of the shortest side
        found = find_chart_square(img, roi_size_px=roi)
        given = chart_square_at(img, found.corners, roi_size_px=roi)
        assert (given.dark_level, given.lit_level, given.image_shape) == \
            (found.dark_level, found.lit_level, found.image_shape)
        assert np.array_equal(given.corners, found.corners) and not given.cut
        for g, f in zip(given.edges, found.edges):
            assert (g.name, g.roi, g.inside, g.orientation, g.p0, g.p1, g.cut) == \
                (f.name, f.roi, f.inside, f.orientation, f.p0, f.p1, f.cut)
            assert (g.length_px, g.angle_deg, g.straightness_px) == pytest.approx((f.length_px, f.angle_deg, 0.0))
    with pytest.raises(ValueError, match=r"the square given has sides of 20 px; an edge ROI needs 16 px"):
        chart_square_at(img, np.array([[10.0, 10], [30, 10], [30, 30], [10, 30]]), roi_size_px=ROI_PX)


def test_a_low_contrast_square_given_by_hand_needs_min_contrast(tmp_path: Path):
    """A 30 degree view, and the same view with its square lit by a ghost to 0.36 against the
    chart's 0.6 (contrast 1.67, under the checks' 2). Given by hand at its true corners, the
    first square measures what the finder measures (within 0.001; 0.0002 here). The second,
    given with nothing else, has every side refused for its contrast (one line, nothing
    written); with min_contrast 1.5 its sides are measured, rectified as a found square is,
    each within 0.025 of the first photo's (+0.011 to +0.017 here: the 8-bit JPEG's coding
    error on a step 2.4 times smaller), and the record says what was given and relaxed."""
    d = _folder(tmp_path / "in", [("v0.jpg", 0.0, {}), ("v.jpg", 30.0, {}), ("w.jpg", 30.0, {})])
    corners = _hand_photo(d, dark=DARK)
    (d / "w.jpg").write_bytes((d / "v.jpg").read_bytes())
    doc = yaml.safe_load((d / "captures.yaml").read_text())
    doc["images"][2].update(_hand(corners))
    (d / "captures.yaml").write_text(yaml.safe_dump(doc, sort_keys=False))
    _, found, given = ingest(d, tmp_path / "a", roi_size_px=ROI_PX).images
    assert found["edges"] == given["edges"] == ["top", "right", "bottom", "left"]
    assert given["edge_mean_mtf"] == pytest.approx(found["edge_mean_mtf"], abs=0.001)

    _hand_photo(d, dark=0.36)
    doc["images"] = doc["images"][:2]
    doc["images"][1].update(_hand(corners))
    (d / "captures.yaml").write_text(yaml.safe_dump(doc, sort_keys=False))
    with pytest.raises(IngestError, match=r"images\[1\] \(file 'v\.jpg'\): no edge of the chart square passed "
                                          r"the checks: top edge: contrast 1\.\d\d < 2; right edge: contrast") as info:
        ingest(d, tmp_path / "out", roi_size_px=ROI_PX)
    assert "\n" not in str(info.value) and not (tmp_path / "out").exists()
    doc["images"][1]["min_contrast"] = 1.5
    (d / "captures.yaml").write_text(yaml.safe_dump(doc, sort_keys=False))
    rec = ingest(d, tmp_path / "out", roi_size_px=ROI_PX).images[1]
    assert rec["rectified"] and rec["foreshortened"] == "vertical"
    assert rec["edges"] == ["top", "right", "bottom", "left"], rec["rejected"]
    assert rec["square_corners"] == doc["images"][1]["square_corners"]
    assert "square_corners given in captures.yaml: the square is neither searched for nor refined; " \
           "its ROIs are placed on the given sides" in rec["warnings"]
    assert "edge checks relaxed in captures.yaml: min_contrast 1.5 (default 2)" in rec["warnings"]
    assert rec["edge_mean_mtf"] == pytest.approx(found["edge_mean_mtf"], abs=0.025)


def test_the_relaxed_checks_reach_measure_chart_square(tmp_path: Path, monkeypatch):
    """The edge checks an image relaxes are passed to measure_chart_square under its own
    names; a square the finder finds gets no such keyword (its defaults), so that photos
    without the settings are measured exactly as before them."""
    import airr.data.ingest as ingest_module

    seen = []
    measure = ingest_module.measure_chart_square

    def spy(*args, **kwargs):
        seen.append({k: kwargs[k] for k in EDGE_CHECKS if k in kwargs})
        return measure(*args, **kwargs)

    monkeypatch.setattr(ingest_module, "measure_chart_square", spy)
    d = _folder(tmp_path / "in", [("v0.jpg", 0.0, {}), ("v.jpg", 30.0, {})])
    corners = _hand_photo(d, dark=DARK)
    doc = yaml.safe_load((d / "captures.yaml").read_text())
    doc["images"][1].update(_hand(corners, min_contrast=1.5, level_tolerance=0.4))
    (d / "captures.yaml").write_text(yaml.safe_dump(doc, sort_keys=False))
    rec = ingest(d, tmp_path / "out", roi_size_px=ROI_PX).images[1]
    assert seen == [{}, {"min_contrast": 1.5, "level_tolerance": 0.4}]
    assert "edge checks relaxed in captures.yaml: min_contrast 1.5 (default 2), level_tolerance 0.4 " \
           "(default 0.25)" in rec["warnings"]


_CORNERS = [[100.0, 80.0], [300.0, 90.0], [290.0, 290.0], [90.0, 280.0]]


@pytest.mark.parametrize(
    "extra, message",
    [
        ({"square_corners": _CORNERS, "min_contrast": 1},
         r"min_contrast=1 must be None or a finite number > 1 \(the lit / dark plateau ratio an edge needs\)$"),
        ({"square_corners": _CORNERS, "min_contrast": "low"}, r"min_contrast='low' must be None or a finite number > 1"),
        ({"square_corners": _CORNERS, "min_contrast": True}, r"min_contrast=True must be None or a finite number > 1"),
        ({"square_corners": _CORNERS, "level_tolerance": 0.5},
         r"level_tolerance=0\.5 must be None or a finite number > 0 and < 0\.5 \(fraction of the lit - dark range\)$"),
        ({"min_contrast": 1.5}, r"min_contrast=1\.5 relaxes the edge checks of a square given by hand and needs "
                                r"square_corners \(a square the finder finds keeps them; roi edges are not checked\)$"),
        ({"roi": [0, 0, 32, 32], "level_tolerance": 0.4}, r"level_tolerance=0\.4 relaxes the edge checks .* needs square_corners"),
        ({"square_corners": _CORNERS[:3]}, r"square_corners=\[\[100\.0, 80\.0\], .*\] must be 4 corners \[x, y\] "
                                           r"\(upright photo px\), top-left first, then clockwise on screen$"),
        ({"square_corners": [[1, 2], [3, "x"], [5, 6], [7, 8]]}, r"square_corners=.* must be 4 corners \[x, y\]"),
        ({"square_corners": _CORNERS[::-1]}, r"square_corners=.* top-left first, then clockwise on screen \(a convex "
                                             r"quadrilateral\)$"),
        ({"square_corners": _CORNERS[1:] + _CORNERS[:1]}, r"square_corners=.* top-left first, then clockwise on screen \(a convex"),
        ({"square_corners": [[-1.0, 80.0]] + _CORNERS[1:]}, r"square_corners=.* must be finite and >= 0 \(photo px\)$"),
        ({"square_corners": _CORNERS, "roi": [0, 0, 32, 32]},
         r"roi and square_corners both replace the chart square's finder; give one$"),
    ],
)
def test_bad_hand_square_settings_are_one_line(tmp_path: Path, extra: dict, message: str):
    d = _folder(tmp_path / "in", [("v0.jpg", 0.0, {}), ("v.jpg", 30.0, extra)])
    with pytest.raises(IngestError, match=r"^airr\.data\.ingest\(\): .*captures\.yaml: images\[1\] "
                                          r"\(file 'v\.jpg'\): " + message) as info:
        load_captures(d)
    assert "\n" not in str(info.value)


def test_hand_square_settings_are_read(tmp_path: Path):
    """The relaxed checks reach CaptureSpec.edge_checks under measure_chart_square's names;
    an image without them relaxes nothing."""
    d = _folder(tmp_path / "in", [("v0.jpg", 0.0, {}),
                                  ("v.jpg", 30.0, {"square_corners": _CORNERS, "min_contrast": 1.5,
                                                   "level_tolerance": 0.4})])
    plain, hand = load_captures(d).images
    assert plain.square_corners is None and plain.edge_checks == {}
    assert hand.square_corners == tuple(tuple(c) for c in _CORNERS)
    assert hand.edge_checks == {"min_contrast": 1.5, "level_tolerance": 0.4}
    assert EDGE_CHECKS == {"min_contrast": 2.0, "level_tolerance": 0.25}


def test_hand_corners_outside_the_photo_are_one_line(tmp_path: Path):
    d = _folder(tmp_path / "in", [("v0.jpg", 0.0, {}),
                                  ("v.jpg", 30.0, {"square_corners": [[100.0, 80.0], [600.0, 90.0], [290.0, 290.0],
                                                                      [90.0, 280.0]]})])
    _hand_photo(d, dark=DARK)
    with pytest.raises(IngestError, match=r"images\[1\] \(file 'v\.jpg'\): square_corners=\[\[100\.0, 80\.0\], "
                                          r"\[600\.0, 90\.0\], .*\] reach outside the 560 x 390 photo") as info:
        ingest(d, tmp_path / "out", roi_size_px=ROI_PX)
    assert "\n" not in str(info.value) and not (tmp_path / "out").exists()
