"""Real captures in: a folder of camera files + ``captures.yaml`` -> a standard dataset.

:func:`ingest` reads ``captures.yaml`` (schema: :func:`load_captures`, docs/real-captures.md),
decodes every photo to linear luminance (:mod:`airr.data.camera`), derives its pixel pitch
at the mid-air image plane, finds the chart square (:func:`airr.mtf.find_chart_square`;
oblique captures are first rectified with the square's homography,
:func:`airr.mtf.rectify.rectify_chart`), measures its edges
(:func:`airr.mtf.measure_chart_square`) and writes, into a temporary folder moved into place
at the end (bad input leaves nothing in ``out``):

* ``manifest.yaml`` (:mod:`airr.data.manifest`): one ``midair`` capture per accepted edge,
  ``shot`` = the photo's name, ``edge`` = the side, ``mean_mtf_stderr`` = the photo's spread
  between edges; ``source_captures: false`` when there are no ``kind: source`` photos;
* one linear 16-bit PNG per edge (``<photo>_<edge>.png``, rotated so the edge is near-vertical,
  code = 65535 x linear luminance, ``scale: 1``);
* ``contact_sheet.png``: every photo's thumbnail and a zoom on its square, with the square
  (blue), accepted ROIs (green) and rejected ones (red);
* ``ingest.json``: per photo its pitch (and the pitch across each edge), ROIs in the photo's
  own pixels, edge angles, the foreshortened axis and where it came from, mean MTF (f <= 1
  and <= 0.6 lp/mm) with the spread between edges, MTF50 and the warnings.

Pitch (mm at the image plane), in this order: ``chart.square_side_mm`` / the square's side in
pixels if given (checked against the camera's pitch, when that can be computed too, to 5 %);
else ``pixel_size * (distance - f) / f`` with ``pixel_size`` = ``camera.pixel_size_mm`` or
``camera.sensor_width_mm`` / the file's stored width (the sensor's rows, also when the EXIF
orientation turns the photo on its side), ``f`` = the image's or camera's
``focal_length_mm`` or the file's EXIF focal length.

Photos are decoded upright (their EXIF orientation applied, :func:`airr.data.camera.read_camera_image`),
so ROIs in ``captures.yaml`` and the corners and ROIs in ``ingest.json`` are in the upright
photo's pixels; ``ingest.json`` records each file's ``exif_orientation``.

Oblique photos: the axis of the upright photo that the view shortens (``foreshortened``:
``horizontal`` for a camera turned about the upright photo's vertical axis, ``vertical`` for
one turned about its horizontal axis) is the image's or the camera's ``foreshortened``
setting, else the square's shorter direction where its shape is clear (:data:`AUTO_ASPECT`),
else ``horizontal`` with a warning. It cannot be read from the EXIF orientation: the tag
says how the photo is to be turned for display, not which way the camera was moved (the
2024-09-08 photos, tagged 8, are foreshortened vertically once turned upright, along the
stored rows as the 2024-09-06 photos, tagged 1). The rectification keeps the photo's pitch
along the other axis; an unrectified measurement (a cut square, given ROIs) uses
pitch / cos(angle) across the edges whose normal lies along the foreshortened axis.

By hand: an image's ``roi`` replaces the finder with edge ROIs measured as they are (no
rectification, none of the edge checks); its ``square_corners`` replace the finder's search
and refinement with the square's corners (:func:`airr.mtf.chart.chart_square_at`), which is then rectified and
measured as a found one, checks included. Only with ``square_corners`` may an image relax two
of those checks (``min_contrast``, ``level_tolerance``: :func:`airr.mtf.measure_chart_square`'s),
for a photo whose ghost light leaves its sides below them; a square the finder finds always
keeps them, since they keep the unlit surround and a bezel from passing for the chart.

Failures: every photo is tried even after one has failed, and the one error then names each
failing photo (its ``images[i]`` entry and file) with its reason, so that a user can fix them
all before the next run; nothing is written.
"""
from __future__ import annotations

import inspect
import json
import math
import os
import shutil
import tempfile
from dataclasses import dataclass, field
from functools import partial
from pathlib import Path
from typing import Any, Callable

import cv2
import numpy as np
import yaml

from airr._config import unknown_key
from airr._stats import standard_error
from airr._validate import is_number, number
from airr.data.camera import CAMERA_ENCODINGS, exif_focal_length_mm, pixel_pitch_mm, read_camera_image
from airr.data.manifest import MANIFEST_NAME, MANIFEST_VERSION, load_dataset
from airr.mtf.chart import ChartMTF, ChartSquare, chart_square_at, find_chart_square, measure_chart_square
from airr.mtf.rectify import FORESHORTENED_AXES, LEVEL_BELOW_DEG, rectify_chart
from airr.mtf.slanted_edge import slanted_edge_mtf

__all__ = [
    "CAPTURES_NAME",
    "EDGE_CHECKS",
    "PITCH_AGREEMENT",
    "CaptureSpec",
    "CapturesFile",
    "IngestError",
    "IngestResult",
    "ingest",
    "load_captures",
    "square_aspect",
]

CAPTURES_NAME = "captures.yaml"
#: Largest relative disagreement between two sources of the pixel pitch.
PITCH_AGREEMENT = 0.05
#: Largest relative disagreement between sensor_width_mm / width and pixel_size_mm.
PIXEL_SIZE_AGREEMENT = 0.01
_API = "airr.data.ingest()"
_TOP = ("camera", "chart", "encoding", "scene", "images", "description")
_CAMERA = ("sensor_width_mm", "pixel_size_mm", "focal_length_mm", "distance_mm", "foreshortened")
_CHART = ("square_side_mm",)
_IMAGE = ("file", "kind", "floating_distance_mm", "observation_angle_deg", "distance_mm",
          "focal_length_mm", "foreshortened", "roi", "square_corners", "min_contrast", "level_tolerance")
#: the edge checks an image with ``square_corners`` may relax, and their defaults (the owner is
#: :func:`airr.mtf.measure_chart_square`)
EDGE_CHECKS = {k: inspect.signature(measure_chart_square).parameters[k].default
               for k in ("min_contrast", "level_tolerance")}
_KINDS = ("midair", "source")
#: ``foreshortened`` values: the upright photo's axis an oblique view shortens, or ``auto``
FORESHORTENED = ("auto", *FORESHORTENED_AXES)
#: ``auto`` takes the axis from the square's shape only where its height / width is this far
#: from 1: the bundled 0-degree squares are distorted by the mid-air image itself by more than
#: a 5-10 degree view shortens them (docs/real-captures.md, "captures.yaml")
AUTO_ASPECT = 0.05


class IngestError(ValueError):
    """Bad ingest input; ``str()`` is one line naming the file and the problem."""


@dataclass(frozen=True)
class CaptureSpec:
    """One ``images`` entry of ``captures.yaml`` (validated)."""

    file: str
    kind: str
    floating_distance_mm: float | None
    observation_angle_deg: float
    distance_mm: float | None
    focal_length_mm: float | None
    rois: tuple[tuple[int, int, int, int], ...] | None
    foreshortened: str | None = None  # None: camera.foreshortened
    #: ``(4, 2)`` corners given by hand (upright photo px, top-left first, clockwise on screen)
    square_corners: tuple[tuple[float, float], ...] | None = None
    #: relaxed edge checks (:data:`EDGE_CHECKS`; only with ``square_corners``); None: the default
    min_contrast: float | None = None
    level_tolerance: float | None = None

    @property
    def edge_checks(self) -> dict[str, float]:
        """The edge checks this image relaxes, as keyword arguments of
        :func:`airr.mtf.measure_chart_square` (empty: its defaults)."""
        return {k: getattr(self, k) for k in EDGE_CHECKS if getattr(self, k) is not None}


@dataclass(frozen=True)
class CapturesFile:
    """``captures.yaml`` (validated): camera, chart, encoding, scene block and images."""

    path: Path
    sensor_width_mm: float | None
    pixel_size_mm: float | None
    focal_length_mm: float | None
    distance_mm: float | None
    square_side_mm: float | None
    encoding: str
    scene: dict
    images: tuple[CaptureSpec, ...]
    description: str = ""
    foreshortened: str = "auto"


@dataclass
class IngestResult:
    """What :func:`ingest` wrote: the folder, the per-photo records of ``ingest.json`` and the
    number of edges (captures) in the manifest."""

    out: Path
    images: list[dict]
    n_edges: int
    warnings: list[str] = field(default_factory=list)


# --- captures.yaml ----------------------------------------------------------------------------


def _err(path: Path, where: str, text: str) -> IngestError:
    return IngestError(f"{_API}: {path}: {where}{': ' if where else ''}{text}")


def _unknown(path: Path, where: str, mapping: dict, allowed: tuple[str, ...]) -> None:
    text = unknown_key(mapping, allowed)
    if text is not None:
        raise _err(path, where, text)


def _rois(path: Path, where: str, value: Any) -> tuple[tuple[int, int, int, int], ...] | None:
    if value is None:
        return None

    def one(v: Any) -> tuple[int, int, int, int]:
        if not (isinstance(v, (list, tuple)) and len(v) == 4
                and all(is_number(i, integer=True) for i in v)):
            raise _err(path, where, f"roi={value!r} must be [x, y, w, h] (integers) or a list of them")
        if v[0] < 0 or v[1] < 0 or v[2] < 16 or v[3] < 16:
            raise _err(path, where, f"roi={list(v)!r} needs x, y >= 0 and w, h >= 16")
        return tuple(int(i) for i in v)  # type: ignore[return-value]

    if isinstance(value, (list, tuple)) and value and all(isinstance(v, (list, tuple)) for v in value):
        return tuple(one(v) for v in value)
    return (one(value),)


def _square_corners(path: Path, where: str, value: Any) -> tuple[tuple[float, float], ...] | None:
    """A ``square_corners`` value: 4 finite ``[x, y]`` >= 0, a convex quadrilateral whose
    first corner is the top-left one (least x + y) and which runs clockwise on screen (y down),
    as ``ingest.json``'s ``square_corners``."""
    if value is None:
        return None
    form = "must be 4 corners [x, y] (upright photo px), top-left first, then clockwise on screen"
    if not (isinstance(value, (list, tuple)) and len(value) == 4
            and all(isinstance(c, (list, tuple)) and len(c) == 2 and all(is_number(v) for v in c) for c in value)):
        raise _err(path, where, f"square_corners={value!r} {form}")
    q = np.array(value, dtype=float)
    if not np.all(np.isfinite(q)) or np.any(q < 0):
        raise _err(path, where, f"square_corners={value!r} must be finite and >= 0 (photo px)")
    e = np.roll(q, -1, axis=0) - q  # side k runs from corner k to corner k + 1
    turn = e[:, 0] * np.roll(e, -1, axis=0)[:, 1] - e[:, 1] * np.roll(e, -1, axis=0)[:, 0]
    if not np.all(turn > 0) or int(np.argmin(q.sum(axis=1))) != 0:
        raise _err(path, where, f"square_corners={value!r} {form} (a convex quadrilateral)")
    return tuple((float(x), float(y)) for x, y in q)


def _foreshortened(path: Path, where: str, value: Any) -> str | None:
    if value is None or value in FORESHORTENED:
        return value
    raise _err(path, where, f"foreshortened={value!r} is unknown; allowed: {', '.join(FORESHORTENED)} "
               "(the upright photo's axis an oblique view shortens the square along)")


def load_captures(folder: str | os.PathLike) -> CapturesFile:
    """Read and check ``folder/captures.yaml`` (schema in docs/real-captures.md).

    Raises:
        IngestError: a missing or invalid file, an unknown key, a wrong type or value; the
            message names the file, the entry and the key.
    """
    folder = Path(folder)
    path = folder / CAPTURES_NAME
    if not folder.is_dir():
        raise IngestError(f"{_API}: input folder {str(folder)!r} does not exist")
    if not path.is_file():
        raise IngestError(f"{_API}: {path}: does not exist (the input folder needs {CAPTURES_NAME})")
    try:
        doc = yaml.safe_load(path.read_text())
    except yaml.YAMLError as exc:
        raise IngestError(f"{_API}: {path}: is not valid YAML: {' '.join(str(exc).split())}") from None
    if not isinstance(doc, dict):
        raise _err(path, "", "must be a mapping with keys " + ", ".join(_TOP))
    _unknown(path, "top level", doc, _TOP)
    cam = doc.get("camera") or {}
    if not isinstance(cam, dict):
        raise _err(path, "camera", f"={cam!r} must be a mapping")
    _unknown(path, "camera", cam, _CAMERA)
    chart = doc.get("chart") or {}
    if not isinstance(chart, dict):
        raise _err(path, "chart", f"={chart!r} must be a mapping")
    _unknown(path, "chart", chart, _CHART)
    encoding = doc.get("encoding", "srgb")
    if encoding not in CAMERA_ENCODINGS:
        raise _err(path, "", f"encoding={encoding!r} is unknown; allowed: {', '.join(CAMERA_ENCODINGS)}")
    scene = doc.get("scene") or {}
    if not isinstance(scene, dict):
        raise _err(path, "scene", f"={scene!r} must be a mapping of SceneConfig fields")
    description = doc.get("description", "")
    if not isinstance(description, str):
        raise _err(path, "", f"description={description!r} must be a string")
    images = doc.get("images")
    if not isinstance(images, list) or not images:
        raise _err(path, "", f"images={images!r} must be a non-empty list")
    specs = []
    for i, e in enumerate(images):
        where = f"images[{i}]"
        if not isinstance(e, dict):
            raise _err(path, where, f"must be a mapping with keys {', '.join(_IMAGE)}; got {e!r}")
        file = e.get("file")
        if not isinstance(file, str) or not file:
            raise _err(path, where, f"file={file!r} must be a non-empty path string")
        where = f"images[{i}] (file {file!r})"
        _unknown(path, where, e, _IMAGE)
        kind = e.get("kind", "midair")
        if kind not in _KINDS:
            raise _err(path, where, f"kind={kind!r} is unknown; allowed: {', '.join(_KINDS)}")
        if "observation_angle_deg" not in e:
            raise _err(path, where, "observation_angle_deg is missing")
        here = partial(_err, path, where)  # the error of a bad value in this entry
        checks = {
            "min_contrast": number("min_contrast", e.get("min_contrast"), gt=1, allow_none=True,
                                   unit="the lit / dark plateau ratio an edge needs", error=here),
            "level_tolerance": number("level_tolerance", e.get("level_tolerance"), gt=0, lt=0.5, allow_none=True,
                                      unit="fraction of the lit - dark range", error=here),
        }
        corners = _square_corners(path, where, e.get("square_corners"))
        if corners is not None and e.get("roi") is not None:
            raise _err(path, where, "roi and square_corners both replace the chart square's finder; give one")
        for key, value in checks.items():
            if value is not None and corners is None:
                raise _err(path, where, f"{key}={value:g} relaxes the edge checks of a square given by hand and "
                           "needs square_corners (a square the finder finds keeps them; roi edges are not checked)")
        angle = number("observation_angle_deg", e["observation_angle_deg"], ge=-40, le=40, unit="degrees", error=here)
        dist = number("floating_distance_mm", e.get("floating_distance_mm"), gt=0, unit="mm", allow_none=True, error=here)
        if kind == "midair" and dist is None:
            raise _err(path, where, "floating_distance_mm is missing (required for kind: midair)")
        specs.append(CaptureSpec(
            file=file,
            kind=kind,
            floating_distance_mm=dist,
            observation_angle_deg=float(angle),
            distance_mm=number("distance_mm", e.get("distance_mm"), gt=0, unit="mm", allow_none=True, error=here),
            focal_length_mm=number("focal_length_mm", e.get("focal_length_mm"), gt=0, unit="mm", allow_none=True, error=here),
            rois=_rois(path, where, e.get("roi")),
            foreshortened=_foreshortened(path, where, e.get("foreshortened")),
            square_corners=corners,
            **checks,
        ))
    files = [s.file for s in specs]
    for i, f in enumerate(files):
        if f in files[:i]:
            raise _err(path, f"images[{i}] (file {f!r})", f"repeats images[{files.index(f)}]")
    length = dict(gt=0, unit="mm", allow_none=True)  # an optional length
    in_camera, in_chart = partial(_err, path, "camera"), partial(_err, path, "chart")
    return CapturesFile(
        path=path,
        sensor_width_mm=number("sensor_width_mm", cam.get("sensor_width_mm"), **length, error=in_camera),
        pixel_size_mm=number("pixel_size_mm", cam.get("pixel_size_mm"), **length, error=in_camera),
        focal_length_mm=number("focal_length_mm", cam.get("focal_length_mm"), **length, error=in_camera),
        distance_mm=number("distance_mm", cam.get("distance_mm"), **length, error=in_camera),
        square_side_mm=number("square_side_mm", chart.get("square_side_mm"), **length, error=in_chart),
        encoding=encoding,
        scene=dict(scene),
        images=tuple(specs),
        description=description,
        foreshortened=_foreshortened(path, "camera", cam.get("foreshortened")) or "auto",
    )


# --- per photo --------------------------------------------------------------------------------


def _camera_pitch(cf: CapturesFile, spec: CaptureSpec, file: Path, width: int, where: str) -> tuple[float | None, str]:
    """The camera's pitch (mm) and how it was derived, or (None, why not)."""
    pix = cf.pixel_size_mm
    if cf.sensor_width_mm is not None:
        from_width = cf.sensor_width_mm / width
        if pix is not None and abs(from_width / pix - 1) > PIXEL_SIZE_AGREEMENT:
            raise _err(cf.path, where,
                       f"camera.sensor_width_mm={cf.sensor_width_mm:g} / {width} px = {from_width:.6g} mm "
                       f"contradicts camera.pixel_size_mm={pix:g} (more than {PIXEL_SIZE_AGREEMENT:.0%} apart); "
                       "give one of them")
        pix = from_width if pix is None else pix
    if pix is None:
        return None, "no camera.sensor_width_mm or pixel_size_mm"
    dist = spec.distance_mm if spec.distance_mm is not None else cf.distance_mm
    if dist is None:
        return None, "no distance_mm"
    f, f_from = spec.focal_length_mm, "focal_length_mm"
    if f is None:
        f, f_from = cf.focal_length_mm, "camera.focal_length_mm"
    if f is None:
        f, f_from = exif_focal_length_mm(file), "EXIF"
    if f is None:
        return None, "no focal length (none given and none in the file's EXIF)"
    if dist <= f:
        raise _err(cf.path, where, f"distance_mm={dist:g} must exceed the focal length {f:g} mm ({f_from})")
    return pixel_pitch_mm(pix, dist, f), f"camera: pixel {pix * 1e3:.4g} um, f {f:g} mm ({f_from}), distance {dist:g} mm"


def _measure_rois(img: np.ndarray, rois, pitch: float, cf: CapturesFile, where: str, angle: float,
                  axis: str | None):
    """Given ROIs (no finder): each measured as it is; on an oblique capture the edges whose
    normal lies along the foreshortened ``axis`` (near-vertical edges for ``"horizontal"``,
    near-horizontal ones for ``"vertical"``) use the pitch pitch / cos(angle) across them
    (no rectification without a square)."""
    h, w = img.shape
    across = "vertical" if axis == "horizontal" else "horizontal"  # the edges the axis crosses
    out = []
    for roi in rois:
        x, y, rw, rh = roi
        if x + rw > w or y + rh > h:
            raise _err(cf.path, where, f"roi={list(roi)!r} reaches outside the {w}x{h} photo")
        crop = img[y : y + rh, x : x + rw]
        try:
            res = slanted_edge_mtf(crop, pitch)
        except ValueError as exc:
            raise _err(cf.path, where, f"roi={list(roi)!r}: no measurable slanted edge ({exc})") from None
        if res.orientation == across and angle and axis is not None:
            res = slanted_edge_mtf(crop, pitch / math.cos(math.radians(angle)))
        if res.orientation == "horizontal":
            crop = np.ascontiguousarray(np.rot90(crop))
            res = slanted_edge_mtf(crop, res.pixel_pitch)
        out.append((roi, crop, res))
    return out


def square_aspect(corners: np.ndarray) -> float:
    """The square's height over its width along the photo's axes: ``sy / sx`` of the affine
    map ``A = [u v]`` from a unit square to the quadrilateral (``u``, ``v`` its mean top and
    left side vectors). If ``A = diag(sx, sy) R`` (a square turned by R in the image plane,
    then shortened along a photo axis), ``A A^T = diag(sx^2, sy^2)`` whatever R is, so the
    square's own slant does not mix the two extents as its sides' lengths do."""
    c = np.asarray(corners, dtype=float)
    u = 0.5 * ((c[1] - c[0]) + (c[2] - c[3]))
    v = 0.5 * ((c[3] - c[0]) + (c[2] - c[1]))
    return float(math.hypot(u[1], v[1]) / math.hypot(u[0], v[0]))


def _foreshortened_axis(cf: CapturesFile, spec: CaptureSpec, square: ChartSquare | None
                        ) -> tuple[str, str, list[str]]:
    """``(axis, where it came from, warnings)`` for an oblique photo: the image's or the
    camera's ``foreshortened`` when given, else the square's shorter direction where its
    shape says so clearly (:data:`AUTO_ASPECT`), else ``horizontal`` (a camera turned about
    the photo's vertical axis, the only convention before the setting), with a warning."""
    aspect = None if square is None or square.cut else square_aspect(square.corners)
    shape = None
    if aspect is not None and abs(aspect - 1.0) >= AUTO_ASPECT:
        shape = "vertical" if aspect < 1.0 else "horizontal"
    given, key = ((spec.foreshortened, "foreshortened") if spec.foreshortened is not None
                  else (cf.foreshortened, "camera.foreshortened"))
    warnings = []
    if given in FORESHORTENED_AXES:
        if shape is not None and shape != given:
            warnings.append(f"{key}: {given}, but the square's height / width is {aspect:.3f}: it looks "
                            f"foreshortened {shape}ly; {given} is used (check the setting)")
        return given, key, warnings
    if shape is not None:
        return shape, f"the square's shape (height / width {aspect:.3f})", warnings
    why = ("the mask cuts the square" if square is not None and square.cut
           else "no square (given ROIs)" if square is None
           else f"the square's height / width {aspect:.3f} is within {AUTO_ASPECT:g} of 1")
    warnings.append(f"foreshortened axis assumed horizontal (a camera turned about the photo's vertical axis): "
                    f"{why}, and captures.yaml does not say; set foreshortened: horizontal or vertical")
    return "horizontal", f"assumed ({why})", warnings


def _srgb_u8(img: np.ndarray, white: float) -> np.ndarray:
    v = np.clip(img / max(white, 1e-12), 0, 1)
    v = np.where(v <= 0.0031308, 12.92 * v, 1.055 * v ** (1 / 2.4) - 0.055)
    return np.rint(255 * v).astype(np.uint8)


def _thumbnail(img: np.ndarray, rec: dict, square_corners, width: int = 240) -> np.ndarray:
    """The whole photo (``width`` px wide) and, beside it, a zoom on the square and its ROIs,
    with the square (blue), accepted ROIs (green) and rejected ones (red) drawn on both."""
    h, w = img.shape
    boxes = np.array([r for r, _ in rec["_draw"]], dtype=float).reshape(-1, 4)
    pts = np.r_[boxes[:, :2], boxes[:, :2] + boxes[:, 2:]]
    if square_corners is not None:
        pts = np.r_[pts, np.asarray(square_corners)]
    lo, hi = pts.min(axis=0), pts.max(axis=0)
    half = 0.65 * float(max(hi - lo)) + 8
    cx, cy = 0.5 * (lo + hi)
    zx0, zy0 = int(max(0, cx - half)), int(max(0, cy - half))
    zx1, zy1 = int(min(w, cx + half)), int(min(h, cy + half))
    white = float(np.percentile(img[zy0:zy1, zx0:zx1], 99.5))
    panels = []
    for x0, y0, x1, y1 in ((0, 0, w, h), (zx0, zy0, zx1, zy1)):
        s = width / max(x1 - x0, y1 - y0)
        sub = img[y0:y1, x0:x1]
        small = cv2.resize(sub, (max(1, int(round((x1 - x0) * s))), max(1, int(round((y1 - y0) * s)))),
                           interpolation=cv2.INTER_AREA)
        th = cv2.cvtColor(_srgb_u8(small, white), cv2.COLOR_GRAY2BGR)
        if square_corners is not None:
            q = (np.asarray(square_corners) - [x0, y0]) * s
            cv2.polylines(th, [np.rint(q).astype(np.int32)], True, (255, 128, 0), 1)
        for roi, ok in rec["_draw"]:
            x, y, rw, rh = roi
            p0 = (int(round((x - x0) * s)), int(round((y - y0) * s)))
            p1 = (int(round((x + rw - x0) * s)), int(round((y + rh - y0) * s)))
            cv2.rectangle(th, p0, p1, (0, 200, 0) if ok else (0, 0, 255), 1)
        canvas = np.zeros((width, width, 3), np.uint8)
        canvas[: th.shape[0], : th.shape[1]] = th
        panels.append(canvas)
    out = np.hstack(panels)
    label = f"{rec['file']}  {rec['mean_mtf']:.3f} +- {rec['mean_mtf_stderr']:.3f}"
    cv2.putText(out, label, (5, width - 8), cv2.FONT_HERSHEY_SIMPLEX, 0.45, (255, 255, 255), 1, cv2.LINE_AA)
    return out


def _contact_sheet(thumbs: list[np.ndarray], cols: int = 3) -> np.ndarray:
    hh = max(t.shape[0] for t in thumbs)
    ww = max(t.shape[1] for t in thumbs)
    rows = math.ceil(len(thumbs) / cols)
    sheet = np.zeros((rows * hh, min(cols, len(thumbs)) * ww, 3), np.uint8)
    for i, t in enumerate(thumbs):
        r, c = divmod(i, cols)
        sheet[r * hh : r * hh + t.shape[0], c * ww : c * ww + t.shape[1]] = t
    return sheet


def _finite(x: float) -> float | None:
    return float(x) if math.isfinite(x) else None


@dataclass
class _Photo:
    """One photo's share of the dataset (built by :func:`_ingest_photo`)."""

    record: dict
    entries: list[dict]
    crops: dict[str, np.ndarray]
    thumb: np.ndarray
    warnings: list[str]
    line: str


def _ingest_photo(cf: CapturesFile, i: int, spec: CaptureSpec, in_dir: Path, roi_size_px: int) -> _Photo:
    """Decode, find, measure one photo.

    Raises:
        IngestError: this photo cannot be used (the message names it and why).
    """
    where = f"images[{i}] (file {spec.file!r})"
    file = in_dir / spec.file
    entries: list[dict] = []
    crops: dict[str, np.ndarray] = {}
    try:
        cam = read_camera_image(file, cf.encoding)
    except ValueError as exc:
        raise _err(cf.path, where, str(exc).split(": ", 1)[-1]) from None
    img = cam.image.astype(np.float64)
    h, w = img.shape
    warnings = list(cam.warnings)
    if cam.orientation != 1:
        warnings.append(f"EXIF orientation {cam.orientation} applied: the photo is turned upright ({w} x {h} px) "
                        "before the square is found; ROIs and corners are in the upright photo's pixels")
    # a sensor width in mm is along the file's stored rows, whichever way the photo is turned
    cam_pitch, cam_from = _camera_pitch(cf, spec, file, cam.sensor_width_px, where)
    stem = Path(spec.file).stem
    square: ChartSquare | None = None
    rectified = None
    draw: list[tuple[list[int], bool]] = []
    oblique = spec.observation_angle_deg != 0
    axis = axis_from = None
    given = spec.square_corners is not None
    if given:
        corners = np.array(spec.square_corners)
        if np.any(corners >= [w, h]):
            raise _err(cf.path, where, f"square_corners={[list(c) for c in spec.square_corners]!r} reach outside the "
                       f"{w} x {h} photo (upright, after its EXIF orientation)")
        warnings.append("square_corners given in captures.yaml: the square is neither searched for nor refined; "
                        "its ROIs are placed on the given sides")
    if spec.edge_checks:
        warnings.append("edge checks relaxed in captures.yaml: " + ", ".join(
            f"{k} {v:g} (default {EDGE_CHECKS[k]:g})" for k, v in spec.edge_checks.items()))

    def locate(image: np.ndarray, at: np.ndarray | None) -> ChartSquare:
        """The square in ``image``: taken at the given corners ``at``, else found (refined at ``at``)."""
        if given:
            return chart_square_at(image, at, roi_size_px=roi_size_px)
        return find_chart_square(image, roi_size_px=roi_size_px, corners=at)

    if spec.rois is None:
        try:
            square = locate(img, corners if given else None)
            if oblique:
                axis, axis_from, axis_warnings = _foreshortened_axis(cf, spec, square)
                warnings.extend(axis_warnings)
            if oblique and not square.cut:
                rectified = rectify_chart(img, square, foreshortened=axis)
                work = rectified.image
                # the photo's refined corners mapped into the window, refined there again (a
                # second search of the window can split an unevenly lit square); given corners
                # are taken as they map
                square_r = locate(work, rectified.to_window(square.corners))
            else:
                work, square_r = img, square
        except ValueError as exc:
            raise _err(cf.path, where, str(exc).split(": ", 1)[-1]) from None
        side_px = square_r.side_px
    else:
        work, square_r, side_px = img, None, float("nan")
        if oblique:
            axis, axis_from, axis_warnings = _foreshortened_axis(cf, spec, None)
            warnings.extend(axis_warnings)
    # pitch: from the square's size when given, checked against the camera's
    if cf.square_side_mm is not None:
        if square_r is None:
            raise _err(cf.path, where, "chart.square_side_mm needs the square, but roi is given")
        if not math.isfinite(side_px):
            raise _err(cf.path, where, "chart.square_side_mm needs the square's full side, but the mask cuts "
                       "the square on both sides of every side; leave chart.square_side_mm out")
        pitch, pitch_from = cf.square_side_mm / side_px, f"chart.square_side_mm / {side_px:.1f} px"
        if cam_pitch is not None and abs(pitch / cam_pitch - 1) > PITCH_AGREEMENT:
            raise _err(cf.path, where,
                       f"chart.square_side_mm={cf.square_side_mm:g} gives a pitch of {pitch:.5g} mm, the "
                       f"camera ({cam_from}) {cam_pitch:.5g} mm: more than {PITCH_AGREEMENT:.0%} apart")
    elif cam_pitch is not None:
        pitch, pitch_from = cam_pitch, cam_from
    else:
        raise _err(cf.path, where, f"cannot derive the pixel pitch: {cam_from}, and no chart.square_side_mm")
    measured: list[tuple[str, tuple[int, int, int, int], list[int], np.ndarray, Any]] = []
    chart_mtf: ChartMTF | None = None
    across = {"horizontal": "near-vertical", "vertical": "near-horizontal"}  # the edges an axis crosses
    long_pitch = pitch / math.cos(math.radians(spec.observation_angle_deg))  # along the foreshortened axis
    if square_r is not None:
        oblique_cut = square_r.cut and oblique
        chart_mtf = measure_chart_square(
            work, square_r, pitch,
            horizontal_pitch_mm=long_pitch if oblique_cut and axis == "horizontal" else None,
            vertical_pitch_mm=long_pitch if oblique_cut and axis == "vertical" else None,
            **spec.edge_checks,
        )
        if oblique_cut:
            warnings.append(f"the mask cuts the chart square: not rectified (its shape is not the square's); "
                            f"{across[axis]} edges use the {axis} pitch pitch / cos(angle)")
        warnings.extend(chart_mtf.warnings)
        for em in chart_mtf.edges:
            roi_photo = list(em.edge.roi) if rectified is None else rectified.roi_to_photo(em.edge.roi)
            draw.append((roi_photo, em.accepted))
            if em.accepted:
                measured.append((em.edge.name, em.edge.roi, roi_photo, em.edge.crop(work), em.result))
        if rectified is not None:
            warnings.append(f"rectified with the chart square's homography (observation angle "
                            f"{spec.observation_angle_deg:g} deg); ROIs are bounding boxes in the photo")
            if rectified.turned:
                warnings.append(f"the square's sides are within {LEVEL_BELOW_DEG:g} deg of the axes: rectified "
                                f"onto a square turned by {rectified.rotation_deg:.1f} deg, so that every side is "
                                f"slanted enough to measure")
    else:
        if oblique:
            warnings.append(f"given ROIs on an oblique capture: not rectified; {across[axis]} edges use the "
                            f"{axis} pitch pitch / cos(angle)")
        for k, (roi, crop, res) in enumerate(_measure_rois(img, spec.rois, pitch, cf, where,
                                                          spec.observation_angle_deg, axis)):
            measured.append((f"roi{k}", roi, list(roi), crop, res))
            draw.append((list(roi), True))
            warnings.extend(f"roi{k}: {t}" for t in res.warnings)
    if not measured:  # only with the finder: a given ROI that cannot be measured raised above
        raise _err(cf.path, where, "no edge of the chart square passed the checks: "
                   + "; ".join(f"{e.edge.name} edge: {e.reason}" for e in chart_mtf.edges))
    vals = {f: np.array([m[4].mean_mtf(f) for m in measured]) for f in (1.0, 0.6)}
    n = len(measured)

    m50 = np.array([m[4].mtf50 for m in measured])
    rec = {
        "file": spec.file,
        "kind": spec.kind,
        "floating_distance_mm": spec.floating_distance_mm,
        "observation_angle_deg": spec.observation_angle_deg,
        "pixel_pitch_mm": pitch,
        "pixel_pitch_from": pitch_from,
        "image_size_px": [w, h],
        "exif_orientation": cam.orientation,
        "rectified": rectified is not None,
        "rectified_rotation_deg": None if rectified is None else round(rectified.rotation_deg, 3),
        "foreshortened": axis,
        "foreshortened_from": axis_from,
        "square_corners": None if square is None else np.round(square.corners, 2).tolist(),
        "square_aspect": None if square is None or square.cut else round(square_aspect(square.corners), 4),
        "square_side_px": _finite(side_px),
        "edges": [m[0] for m in measured],
        "rois": [m[2] for m in measured],
        "edge_pitch_mm": [round(float(m[4].pixel_pitch), 8) for m in measured],
        "edge_angles_deg": [round(float(m[4].edge_angle_deg), 3) for m in measured],
        "edge_mean_mtf": [round(float(m[4].mean_mtf(1.0)), 5) for m in measured],
        "mean_mtf": float(vals[1.0].mean()),
        "mean_mtf_stderr": _finite(standard_error(vals[1.0])),
        "mean_mtf_f06": float(vals[0.6].mean()),
        "mean_mtf_f06_stderr": _finite(standard_error(vals[0.6])),
        "mtf50_lp_mm": _finite(float(np.nanmean(m50))) if np.isfinite(m50).any() else None,
        "mtf50_stderr": _finite(standard_error(m50[np.isfinite(m50)])),
        "rejected": [{"edge": e.edge.name, "reason": e.reason} for e in (chart_mtf.edges if chart_mtf else [])
                     if not e.accepted],
        "warnings": warnings,
    }
    rec["_draw"] = draw
    thumb = _thumbnail(img, {**rec, "mean_mtf_stderr": rec["mean_mtf_stderr"] or float("nan")},
                       None if square is None else square.corners)
    del rec["_draw"]
    for name, _, roi_photo, crop, _ in measured:
        if crop.shape != (roi_size_px, roi_size_px):
            raise _err(cf.path, where, f"the {name} edge's ROI is {crop.shape[1]}x{crop.shape[0]} px; the "
                       f"dataset's captures are roi_size_px={roi_size_px} square (give a smaller roi_size_px)")
        fname = f"{stem}_{name}.png"
        crops[fname] = np.clip(np.rint(crop * 65535.0), 0, 65535).astype(np.uint16)
        entry = {
            "file": fname,
            "kind": spec.kind,
            "observation_angle_deg": spec.observation_angle_deg,
            "pixel_pitch_mm": round(pitch, 8),
            "shot": stem,
            "edge": name,
        }
        if spec.floating_distance_mm is not None:
            entry["floating_distance_mm"] = spec.floating_distance_mm
        if rec["mean_mtf_stderr"] is not None:
            entry["mean_mtf_stderr"] = round(rec["mean_mtf_stderr"], 6)
        entries.append(entry)
    line = (f"{spec.file}: pitch {pitch:.5f} mm, {n} edge(s), mean MTF (f <= 1) {rec['mean_mtf']:.4f} +- "
            f"{rec['mean_mtf_stderr'] if rec['mean_mtf_stderr'] is not None else float('nan'):.4f}")
    return _Photo(rec, entries, crops, thumb, [f"{spec.file}: {t}" for t in warnings], line)


def ingest(
    in_dir: str | os.PathLike,
    out_dir: str | os.PathLike,
    *,
    roi_size_px: int = 128,
    overwrite: bool = False,
    progress: Callable[[str], None] | None = None,
) -> IngestResult:
    """Turn camera files + ``captures.yaml`` into a dataset (contents: module docstring).

    Args:
        in_dir: folder with ``captures.yaml`` and the files it names.
        out_dir: dataset folder to write (must not exist or be empty, unless ``overwrite``).
        roi_size_px: side of each edge ROI and of the dataset's captures (px, >= 16).
        overwrite: replace an existing ``out_dir``.
        progress: called with one line per photo.

    Returns:
        :class:`IngestResult`.

    Raises:
        IngestError: bad input (nothing is written); the message names the file and problem.
    """
    say = progress or (lambda line: None)
    in_dir, out_dir = Path(in_dir), Path(out_dir)
    if isinstance(roi_size_px, bool) or int(roi_size_px) != roi_size_px or roi_size_px < 16:
        raise IngestError(f"{_API}: roi_size_px={roi_size_px!r} must be an integer >= 16")
    cf = load_captures(in_dir)
    if out_dir.exists() and (not out_dir.is_dir() or (any(out_dir.iterdir()) and not overwrite)):
        raise IngestError(f"{_API}: out {str(out_dir)!r} exists and is not an empty folder; set overwrite=true")
    records: list[dict] = []
    entries: list[dict] = []
    crops: dict[str, np.ndarray] = {}
    thumbs: list[np.ndarray] = []
    all_warnings: list[str] = []
    failures: list[str] = []  # every photo that cannot be used, so that one run names them all
    for i, spec in enumerate(cf.images):
        if not (in_dir / spec.file).is_file():
            failures.append(f"images[{i}]: file {spec.file!r} does not exist in {str(in_dir)!r}")
            say(f"{spec.file}: failed: does not exist")
            continue
        try:
            photo = _ingest_photo(cf, i, spec, in_dir, roi_size_px)
        except IngestError as exc:
            text = str(exc).removeprefix(f"{_API}: {cf.path}: ")
            failures.append(text)
            say(f"{spec.file}: failed: {text.split(': ', 1)[-1]}")
            continue
        records.append(photo.record)
        entries.extend(photo.entries)
        crops.update(photo.crops)
        thumbs.append(photo.thumb)
        all_warnings.extend(photo.warnings)
        say(photo.line)
    if len(failures) == 1:
        raise IngestError(f"{_API}: {cf.path}: {failures[0]}")
    if failures:
        raise IngestError(f"{_API}: {cf.path}: {len(failures)} of {len(cf.images)} photos failed (nothing "
                          f"written): " + "; ".join(failures))
    pitches = np.array([e["pixel_pitch_mm"] for e in entries])
    scene_pitch = float(np.median(pitches))
    spread = float(np.max(np.abs(pitches / scene_pitch - 1)))
    scene = {"image_size_mm": round(scene_pitch * roi_size_px, 6), "resolution": int(roi_size_px), **cf.scene}
    manifest = {
        "version": MANIFEST_VERSION,
        "description": cf.description or f"ingested by airr-ingest from {in_dir.name}",
        "scene": scene,
        "image_defaults": {"encoding": "linear", "scale": 1.0},
        "source_captures": any(s.kind == "source" for s in cf.images),
        "pixel_pitch_rtol": max(0.01, math.ceil(spread * 1000) / 1000 + 0.001),
        "images": entries,
        "generator": {"program": "airr-ingest", "roi_size_px": int(roi_size_px), "encoding": cf.encoding,
                      "captures": CAPTURES_NAME},
    }
    out_dir.parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix=f".{out_dir.name}.", dir=out_dir.parent))
    try:
        for fname, codes in crops.items():
            if not cv2.imwrite(str(tmp / fname), codes):
                raise OSError(f"cannot write {fname}")
        (tmp / MANIFEST_NAME).write_text(
            "# written by airr-ingest (airr.data.ingest); format: airr/data/manifest.py\n"
            + yaml.safe_dump(manifest, sort_keys=False, width=110)
        )
        cv2.imwrite(str(tmp / "contact_sheet.png"), _contact_sheet(thumbs), [cv2.IMWRITE_PNG_COMPRESSION, 9])
        (tmp / "ingest.json").write_text(json.dumps({"images": records}, indent=1) + "\n")
        try:
            ds = load_dataset(tmp)
        except ValueError as exc:  # e.g. a scene block the manifest refuses
            raise IngestError(f"{_API}: {cf.path}: the dataset written does not load: {exc}") from None
        if out_dir.exists():
            shutil.rmtree(out_dir)
        os.replace(tmp, out_dir)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    return IngestResult(out=out_dir, images=records, n_edges=len(ds.captures), warnings=all_warnings)
