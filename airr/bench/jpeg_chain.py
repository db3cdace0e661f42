"""Synthetic check of the real-capture chain: a rendered chart square through 8-bit sRGB JPEG
against the same render as 16-bit linear PNG, both through airr-ingest.

    python -m airr.bench.jpeg_chain [spp=32] [resolution=600] [quality=95] [out=DIR]
    python -m airr.bench.jpeg_chain fit=true ['distances=[50,150,250]'] [spp=32] ['seed=[0,1,...]']
                                    [single_edge=true] [chart_mm=24] [square_mm=10] [a=1200] [c_mm=0.5]
                                    [out=DIR] [csv=FILE]

The source display shows a lit chart (24 mm, level 1) with a 10 mm dark square (level 0.05)
turned by 6 deg, on a dark surround (0.01). ``airr.render_midair`` renders the mid-air image
(L = 50 mm, 0 deg, a = 1200, c = 0.5 mm, mu = 0.8) over 30 mm at ``resolution`` px (0.05 mm
pitch). The linear render is written twice with OpenCV: as a 16-bit linear PNG and as an
sRGB-encoded 8-bit JPEG; each is ingested (``encoding: linear`` / ``srgb``) and the two mean
MTFs are compared with the reported uncertainty (spread between the four edges). Prints
what it measured; the figures are in docs/real-captures.md.

``fit=true`` (:func:`run_fit`) goes on to the parameters: the chart (a lit ``chart_mm`` square
with a dark ``square_mm`` one) is rendered at each of ``distances`` (0 deg, the truth ``a``,
``c_mm``), both encodings are ingested into one dataset each (four edge captures per
distance, as a real photo gives), every capture gets its own source image
(:func:`add_capture_sources`: the chart as it shows at that capture's field, which the fit
renders instead of a single edge; ``single_edge=true`` leaves them out) and ``airr.fit.fit``
fits each; it prints a and c_mm with their intervals for both, against the truth and against
each other. Several ``seed`` values (a list: ``'seed=[0,1,2]'``, quoted for the shell) repeat
it per seed and end with a summary (how many intervals hold the truth, RMS errors against
the stated sigma); ``csv=FILE`` writes one row per seed and encoding (:func:`fit_rows`;
data/benchmarks/jpeg_chain_fit.csv). ``out`` (relative to the current folder) keeps the PNG,
JPEG and ingested datasets (one sub-folder per seed when there are several); without it they
go to a temporary folder, removed at the end. ``csv`` and several seeds need ``fit=true``,
and the truth must be finite and > 0: refused before anything is rendered.
"""
from __future__ import annotations

import contextlib
import csv
import math
import tempfile
import time
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path

import cv2
import numpy as np
import torch
import yaml

from airr._validate import number
from airr.bench.command import run_command

PROG = "python -m airr.bench.jpeg_chain"


def chart_source(
    n: int = 4096,
    display_mm: float = 120.0,
    chart_mm: float = 24.0,
    square_mm: float = 10.0,
    *,
    centre_mm: tuple[float, float] = (0.0, 0.0),
    turned: bool = False,
) -> torch.Tensor:
    """(n, n) source texture over the display (mid-air-image layout): lit chart (side
    ``chart_mm``), dark square (side ``square_mm``) turned by 6 deg, dark surround.

    ``centre_mm`` = (x, y) (mm, y up) of the chart point shown at the display's centre, and
    ``turned``: the view turned as ``numpy.rot90`` turns an image (what airr-ingest does to a
    near-horizontal edge's crop). A capture cut around (x, y) then shows what a render of
    this source shows around the image centre: the fit renders each capture with its own.
    """
    mm = (np.arange(n) + 0.5) / n * display_mm - display_mm / 2
    xd, yd = np.meshgrid(mm, -mm)
    # np.rot90 shows at (x', y') what was at (y', -x') (offsets from the centre, y up)
    x, y = (yd, -xd) if turned else (xd, yd)
    x, y = x + centre_mm[0], y + centre_mm[1]
    img = np.full((n, n), 0.01, np.float32)
    img[(np.abs(x) < chart_mm / 2) & (np.abs(y) < chart_mm / 2)] = 1.0
    a = math.radians(6.0)
    u, v = x * math.cos(a) + y * math.sin(a), -x * math.sin(a) + y * math.cos(a)
    img[(np.abs(u) < square_mm / 2) & (np.abs(v) < square_mm / 2)] = 0.05
    return torch.from_numpy(cv2.GaussianBlur(img, (0, 0), 0.5))


@contextlib.contextmanager
def _work_dir(out: Path | None, prefix: str) -> Iterator[Path]:
    """``out`` (created), or a temporary folder removed when the block ends."""
    if out is not None:
        Path(out).mkdir(parents=True, exist_ok=True)
        yield Path(out)
        return
    with tempfile.TemporaryDirectory(prefix=prefix) as tmp:
        yield Path(tmp)


def run(spp: int = 32, resolution: int = 600, quality: int = 95, out: Path | None = None, seed: int = 0) -> dict:
    from airr.data.ingest import ingest
    from airr.render import render_midair
    from airr.scene import SceneConfig
    from airr.render.variant import ensure_variant

    ensure_variant()
    scene = SceneConfig(floating_distance_mm=50.0, image_size_mm=0.05 * resolution, resolution=resolution,
                        retroreflector_distance_mm=150.0)
    img = render_midair(scene, 1200.0, 0.5, 0.8, spp=spp, seed=seed, source=chart_source()).numpy()
    v = np.clip(img / (1.25 * float(np.percentile(img, 99.9))), 0, 1)
    with _work_dir(out, "jpeg_chain_") as work:
        results = {}
        for name, encoding in (("linear16", "linear"), ("srgb8", "srgb")):
            d = work / name
            d.mkdir(exist_ok=True)
            if encoding == "linear":
                fname = "render.png"
                cv2.imwrite(str(d / fname), np.rint(v * 65535).astype(np.uint16))
            else:
                fname = "render.jpg"
                s = np.where(v <= 0.0031308, 12.92 * v, 1.055 * v ** (1 / 2.4) - 0.055)
                cv2.imwrite(str(d / fname), np.rint(255 * s).astype(np.uint8), [cv2.IMWRITE_JPEG_QUALITY, quality])
            doc = {
                "camera": {"pixel_size_mm": 0.005, "focal_length_mm": 50.0, "distance_mm": 550.0},  # 0.05 mm
                "chart": {"square_side_mm": None},
                "encoding": encoding,
                "images": [{"file": fname, "kind": "midair", "floating_distance_mm": 50, "observation_angle_deg": 0}],
            }
            (d / "captures.yaml").write_text(yaml.safe_dump(doc))
            res = ingest(d, work / f"{name}_ds", roi_size_px=96, overwrite=True)
            results[name] = res.images[0]
        a, b = results["linear16"], results["srgb8"]
        diff = b["mean_mtf"] - a["mean_mtf"]
        err = math.hypot(a["mean_mtf_stderr"], b["mean_mtf_stderr"])
        return {"linear16": a, "srgb8": b, "diff": diff, "err": err,
                "edge_diff": np.array(b["edge_mean_mtf"]) - np.array(a["edge_mean_mtf"])}


#: Truth of the chain's renders (1/rad, mm, 1).
TRUTH = {"a": 1200.0, "c_mm": 0.5, "mu": 0.8}


@dataclass
class JpegChainSettings:
    """The chain's renders (``spp``, ``resolution`` px, JPEG ``quality``) and, with ``fit``,
    the fit's chart, distances, seeds and truth."""

    spp: int = 32
    resolution: int = 600
    quality: int = 95
    out: str | None = None  #: folder to keep the images and datasets in (default: a temporary one)
    fit: bool = False  #: also fit a and c_mm on both ingested datasets
    chart_mm: float = 24.0  #: side of the fit's lit chart (mm)
    square_mm: float = 10.0  #: side of the fit's dark square (mm)
    distances: list[float] = field(default_factory=lambda: [50.0, 150.0, 250.0])  #: the fit's floating distances (mm)
    seed: list[int] = field(default_factory=lambda: [0])  #: the renders' Monte Carlo seed(s); several need ``fit``
    csv: str | None = None  #: with ``fit``: one row per seed and encoding to this file
    a: float = TRUTH["a"]  #: the fit's true a (1/rad)
    c_mm: float = TRUTH["c_mm"]  #: the fit's true c_mm (mm)
    single_edge: bool = False  #: the fit renders the scene's single edge, not each capture's own chart


def _check_truth(truth: dict) -> None:
    for name, v in truth.items():
        number(f"{PROG}: truth {name}", v, gt=0)


def _check(s: JpegChainSettings) -> None:
    """Refuses settings that do not go together before anything is rendered."""
    if s.csv and not s.fit:
        raise ValueError(f"csv={s.csv!r} needs fit=true (it holds the fit's rows)")
    if not s.seed:
        raise ValueError("seed=[] is empty; allowed: one seed or more, e.g. seed=[0]")
    if len(s.seed) > 1 and not s.fit:
        raise ValueError(f"several seed values (seed={s.seed}) need fit=true")
    if s.fit:
        if not s.distances:
            raise ValueError("distances=[] is empty; allowed: one floating distance (mm) or more")
        _check_truth({"a": s.a, "c_mm": s.c_mm})


def _encode(v: np.ndarray, d: Path, stem: str, encoding: str, quality: int) -> str:
    """Writes the display-referred linear image ``v`` (0..1) as 16-bit PNG or sRGB JPEG."""
    if encoding == "linear":
        cv2.imwrite(str(d / f"{stem}.png"), np.rint(v * 65535).astype(np.uint16))
        return f"{stem}.png"
    s = np.where(v <= 0.0031308, 12.92 * v, 1.055 * v ** (1 / 2.4) - 0.055)
    cv2.imwrite(str(d / f"{stem}.jpg"), np.rint(255 * s).astype(np.uint8), [cv2.IMWRITE_JPEG_QUALITY, quality])
    return f"{stem}.jpg"


def fit_config(quick: bool = False) -> dict:
    """The fit config of :func:`run_fit`: conf/fit.yaml's defaults on the ingested 96 px crops
    binned to 48 px (0.1 mm); ``quick`` shrinks samples and steps (the test)."""
    cfg: dict = {"render": {"resolution": 48}, "progress": False}
    if quick:
        cfg["render"].update(spp=16, reference_spp=128, correction_rounds=1)
        cfg["fit"] = {"noise_draws": 16, "variance_seeds": 1, "profile": False}
        cfg["stages"] = {"joint": {"iterations": 6}}
    return cfg


def run_fit(
    distances: tuple[float, ...] = (50.0, 150.0, 250.0),
    spp: int = 32,
    resolution: int = 600,
    quality: int = 95,
    out: Path | None = None,
    seed: int = 0,
    quick: bool = False,
    chart_mm: float = 24.0,
    square_mm: float = 10.0,
    own_pattern: bool = True,
    truth: dict | None = None,
) -> dict:
    """Renders the chart at ``distances``, ingests it as 16-bit PNG and as sRGB JPEG, fits both.

    ``truth``: the rendered ``a``, ``c_mm`` (and ``mu``); missing keys are :data:`TRUTH`'s.

    With ``own_pattern`` (the default) each ingested capture gets its own source image
    (:func:`add_capture_sources`: the chart placed at the capture's field), so the fit renders
    the chart as the captures show it; without, the fit renders the scene's single edge.

    Returns:
        ``{"linear16": FitResult, "srgb8": FitResult, "truth": the rendered truth, "distances_mm": [...]}``.
    """
    from airr.data import load_dataset
    from airr.data.ingest import ingest
    from airr.fit import fit
    from airr.render import render_midair
    from airr.render.variant import ensure_variant
    from airr.scene import SceneConfig

    truth = {**TRUTH, **(truth or {})}
    _check_truth(truth)
    ensure_variant()
    t0 = time.perf_counter()
    with _work_dir(out, "jpeg_chain_fit_") as work:
        src = chart_source(chart_mm=chart_mm, square_mm=square_mm)
        docs = {name: {"camera": {"pixel_size_mm": 0.005, "focal_length_mm": 50.0, "distance_mm": 550.0},
                       "chart": {"square_side_mm": None}, "encoding": enc,
                       # render_midair traces the image-forming path only: these captures hold no
                       # surface-reflection ghost, so the dataset says so (else the fit adds one)
                       "scene": {"retroreflector_distance_mm": 150.0, "surface_reflection": False}, "images": []}
                for name, enc in (("linear16", "linear"), ("srgb8", "srgb"))}
        for k, dist in enumerate(distances):
            scene = SceneConfig(floating_distance_mm=float(dist), image_size_mm=0.05 * resolution,
                                resolution=resolution, retroreflector_distance_mm=150.0)
            img = render_midair(scene, truth["a"], truth["c_mm"], truth["mu"], spp=spp, seed=seed + 7919 * k,
                                source=src).numpy()
            v = np.clip(img / (1.25 * float(np.percentile(img, 99.9))), 0, 1)
            for name, doc in docs.items():
                d = work / name
                d.mkdir(parents=True, exist_ok=True)
                fname = _encode(v, d, f"L{dist:g}", doc["encoding"], quality)
                doc["images"].append({"file": fname, "kind": "midair", "floating_distance_mm": float(dist),
                                      "observation_angle_deg": 0})
        results = {}
        for name, doc in docs.items():
            (work / name / "captures.yaml").write_text(yaml.safe_dump(doc, sort_keys=False))
            ingest(work / name, work / f"{name}_ds", roi_size_px=96, overwrite=True)
            if own_pattern:
                add_capture_sources(work / f"{name}_ds", 0.05, 0.05 * resolution, chart_mm, square_mm)
            results[name] = fit(load_dataset(work / f"{name}_ds"), fit_config(quick))
        return {**results, "truth": truth, "distances_mm": [float(d) for d in distances],
                "chart_mm": chart_mm, "square_mm": square_mm, "seed": seed, "seconds": time.perf_counter() - t0,
                "own_pattern": own_pattern}


def add_capture_sources(dataset: Path, pitch_mm: float, field_mm: float, chart_mm: float, square_mm: float) -> list[str]:
    """Gives every capture of an ingested chart render its own ``source_image``.

    For each edge capture, ``ingest.json``'s ROI (photo pixels; the render's field of
    ``field_mm`` at ``pitch_mm``, centred on the display) fixes the chart point at the
    capture's centre, and the edge's name whether airr-ingest turned the crop (top and
    bottom: ``numpy.rot90``). :func:`chart_source` at that centre, turned the same way, is
    written as a 16-bit PNG beside the captures and named in ``manifest.yaml``.

    Returns:
        The source image file names, in the manifest's order.
    """
    import json

    records = {Path(r["file"]).stem: r for r in json.loads((dataset / "ingest.json").read_text())["images"]}
    manifest = yaml.safe_load((dataset / "manifest.yaml").read_text())
    names = []
    for entry in manifest["images"]:
        rec = records[entry["shot"]]
        x, y, w, h = rec["rois"][rec["edges"].index(entry["edge"])]
        centre = ((x + w / 2) * pitch_mm - field_mm / 2, field_mm / 2 - (y + h / 2) * pitch_mm)
        turned = entry["edge"] in ("top", "bottom")
        name = f"source_{entry['edge']}_{centre[0]:+.3f}_{centre[1]:+.3f}.png"
        if name not in names:
            src = chart_source(chart_mm=chart_mm, square_mm=square_mm, centre_mm=centre, turned=turned).numpy()
            cv2.imwrite(str(dataset / name), np.rint(np.clip(src, 0, 1) * 65535).astype(np.uint16))
        entry["source_image"] = name
        names.append(name)
    (dataset / "manifest.yaml").write_text(
        "# written by airr-ingest, each capture's source_image added by python -m airr.bench.jpeg_chain\n"
        + yaml.safe_dump(manifest, sort_keys=False, width=110)
    )
    return names


#: Columns of :func:`fit_rows` (and of ``--csv``): errors and interval ends relative to the truth, in %.
FIT_COLUMNS = (
    "seed", "encoding", "true_a", "true_c_mm", "a", "a_lo", "a_hi", "a_err_pct", "a_lo_pct", "a_hi_pct", "a_inside",
    "c_mm", "c_lo", "c_hi", "c_err_pct", "c_lo_pct", "c_hi_pct", "c_inside", "c_identified",
    "chi2", "dof", "seconds",
)


def fit_rows(r: dict) -> list[dict]:
    """One row (:data:`FIT_COLUMNS`) per encoding of a :func:`run_fit` result."""
    t = r["truth"]
    rows = []
    for k in ("linear16", "srgb8"):
        res = r[k]
        e = res.angles[0]
        (a_lo, a_hi), (c_lo, c_hi) = e.a_interval, res.c_mm_interval
        s1 = res.uncertainty.get("stage1", {})
        pa, pc = (lambda v: 100.0 * (v / t["a"] - 1.0)), (lambda v: 100.0 * (v / t["c_mm"] - 1.0))
        rows.append({
            "seed": r["seed"], "encoding": k, "true_a": t["a"], "true_c_mm": t["c_mm"],
            "a": e.a, "a_lo": a_lo, "a_hi": a_hi, "a_err_pct": pa(e.a), "a_lo_pct": pa(a_lo), "a_hi_pct": pa(a_hi), "a_inside": bool(a_lo <= t["a"] <= a_hi),
            "c_mm": res.c_mm, "c_lo": c_lo, "c_hi": c_hi, "c_err_pct": pc(res.c_mm), "c_lo_pct": pc(c_lo),
            "c_hi_pct": pc(c_hi), "c_inside": bool(c_lo <= t["c_mm"] <= c_hi), "c_identified": bool(res.c_identified),
            "chi2": s1.get("chi2", math.nan), "dof": s1.get("dof", 0), "seconds": r["seconds"],
        })
    return rows


def _print_summary(rows: list[dict]) -> None:
    """How many intervals hold the truth, and RMS error against the stated sigma, per encoding."""
    from airr.fit.likelihood import level_quantile

    z = math.sqrt(level_quantile(0.9))  # the 90 % intervals' half-width in sigma
    for enc in ("linear16", "srgb8"):
        rs = [x for x in rows if x["encoding"] == enc]
        inside = sum(x["a_inside"] for x in rs) + sum(x["c_inside"] for x in rs)
        parts = []
        for p in ("a", "c"):
            err = np.array([x[f"{p}_err_pct"] for x in rs])
            sigma = np.array([(x[f"{p}_hi_pct"] - x[f"{p}_lo_pct"]) / (2 * z) for x in rs])
            parts.append(f"{p}: RMS error {np.sqrt(np.mean(err ** 2)):.2f} %, mean {err.mean():+.2f} %, "
                         f"stated sigma {sigma.mean():.2f} %")
        print(f"{enc:9s} over {len(rs)} seeds: {inside} of {2 * len(rs)} intervals hold the truth; " + "; ".join(parts))


def _print_fit(r: dict, rows: list[dict]) -> None:
    """The truth, each encoding's a and c_mm against it (``rows``: :func:`fit_rows` of ``r``)
    and the two encodings against each other."""
    t = r["truth"]
    print(f"truth: a = {t['a']:g} /rad, c_mm = {t['c_mm']:g} mm; distances {r['distances_mm']} mm, d_rr 150 mm; "
          f"chart {r['chart_mm']:g} mm, square {r['square_mm']:g} mm; seed {r['seed']}; {r['seconds']:.0f} s; "
          f"the fit renders {'each capture' + chr(39) + 's own chart pattern' if r['own_pattern'] else 'a single edge'}")
    for x in rows:
        e = r[x["encoding"]].angles[0]
        print(f"{x['encoding']:9s}: a = {x['a']:.1f} [{x['a_lo']:.1f}, {x['a_hi']:.1f}] /rad "
              f"(truth {'inside' if x['a_inside'] else 'OUTSIDE'}), a_per_mm = {e.a_per_mm:.3f} /mm at "
              f"R = {e.R_mm:g} mm; c_mm = {x['c_mm']:.4f} [{x['c_lo']:.4f}, {x['c_hi']:.4f}] "
              f"(truth {'inside' if x['c_inside'] else 'OUTSIDE'}; "
              f"{'identified' if x['c_identified'] else 'NOT identified'}); chi^2/dof {x['chi2']:.1f}/{x['dof']}")
    a, b = r["linear16"], r["srgb8"]
    da, dc = b.angles[0].a - a.angles[0].a, b.c_mm - a.c_mm
    sa = math.hypot(a.angles[0].a_stderr, b.angles[0].a_stderr)
    sc = math.hypot(a.c_mm_stderr, b.c_mm_stderr)
    print(f"JPEG - 16-bit: a {da:+.1f} /rad ({abs(da) / sa:.2f} sigma of the two stderrs), "
          f"c_mm {dc:+.4f} mm ({abs(dc) / sc:.2f} sigma)")


def main(argv: list[str] | None = None) -> int:
    """Runs the chain (and with ``fit=true`` the fits); ``argv`` (``key=value`` overrides)
    defaults to ``sys.argv[1:]``."""
    return run_command(PROG, JpegChainSettings, _run, argv, check=_check, doc=__doc__)


def _run(args: JpegChainSettings) -> int:
    if args.fit:
        rows = []
        for seed in args.seed:
            out = None if not args.out else Path(args.out) / (f"seed{seed}" if len(args.seed) > 1 else "")
            r = run_fit(tuple(args.distances), args.spp, args.resolution, args.quality, out, seed=seed,
                        chart_mm=args.chart_mm, square_mm=args.square_mm, own_pattern=not args.single_edge,
                        truth={"a": args.a, "c_mm": args.c_mm})
            seed_rows = fit_rows(r)
            _print_fit(r, seed_rows)
            rows += seed_rows
        if len(args.seed) > 1:
            _print_summary(rows)
        if args.csv:
            path = Path(args.csv)
            path.parent.mkdir(parents=True, exist_ok=True)
            with path.open("w", newline="") as fh:
                w = csv.DictWriter(fh, fieldnames=FIT_COLUMNS)
                w.writeheader()
                w.writerows({k: (f"{v:.6g}" if isinstance(v, float) else v) for k, v in x.items()} for x in rows)
            print(f"wrote {path}")
        return 0
    r = run(args.spp, args.resolution, args.quality, Path(args.out) if args.out else None, seed=args.seed[0])
    for k in ("linear16", "srgb8"):
        x = r[k]
        print(f"{k:9s}: mean MTF (f <= 1) {x['mean_mtf']:.4f} +- {x['mean_mtf_stderr']:.4f}, "
              f"(f <= 0.6) {x['mean_mtf_f06']:.4f} +- {x['mean_mtf_f06_stderr']:.4f}, MTF50 {x['mtf50_lp_mm']:.3f} "
              f"lp/mm, edges {x['edge_mean_mtf']}")
    print(f"JPEG - 16-bit: {r['diff']:+.4f} (reported uncertainty {r['err']:.4f}, {abs(r['diff']) / r['err']:.2f} sigma); "
          f"per edge {np.round(r['edge_diff'], 4).tolist()}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
