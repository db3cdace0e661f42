"""Synthetic check of the real-capture chain: a rendered chart square through 8-bit sRGB JPEG
against the same render as 16-bit linear PNG, both through airr-ingest.

    python -m airr.bench.jpeg_chain [--spp 32] [--resolution 600] [--quality 95] [--out DIR]

The source display shows a lit chart (24 mm, level 1) with a 10 mm dark square (level 0.05)
turned by 6 deg, on a dark surround (0.01). ``airr.render_midair`` renders the mid-air image
(L = 50 mm, 0 deg, a = 1200, c = 0.5 mm, mu = 0.8) over 30 mm at ``resolution`` px (0.05 mm
pitch). The linear render is written twice with OpenCV: as a 16-bit linear PNG and as an
sRGB-encoded 8-bit JPEG; each is ingested (``encoding: linear`` / ``srgb``) and the two mean
MTFs are compared with the reported uncertainty (spread between the four edges). Prints
what it measured; the figures are in docs/real-captures.md. ``--out`` (relative to the current
folder) keeps the PNG, JPEG and ingested datasets; without it they go to a temporary folder.
"""
from __future__ import annotations

import argparse
import math
import tempfile
from pathlib import Path

import cv2
import numpy as np
import torch
import yaml

PROG = "python -m airr.bench.jpeg_chain"


def chart_source(n: int = 4096, display_mm: float = 120.0) -> torch.Tensor:
    """(n, n) source texture over the display: lit chart, dark slanted square, dark surround."""
    mm = (np.arange(n) + 0.5) / n * display_mm - display_mm / 2
    x, y = np.meshgrid(mm, -mm)
    img = np.full((n, n), 0.01, np.float32)
    img[(np.abs(x) < 12) & (np.abs(y) < 12)] = 1.0
    a = math.radians(6.0)
    u, v = x * math.cos(a) + y * math.sin(a), -x * math.sin(a) + y * math.cos(a)
    img[(np.abs(u) < 5) & (np.abs(v) < 5)] = 0.05
    return torch.from_numpy(cv2.GaussianBlur(img, (0, 0), 0.5))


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
    work = Path(out or tempfile.mkdtemp(prefix="jpeg_chain_"))
    work.mkdir(parents=True, exist_ok=True)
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


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog=PROG, description=__doc__.split("\n")[0])
    ap.add_argument("--spp", type=int, default=32)
    ap.add_argument("--resolution", type=int, default=600)
    ap.add_argument("--quality", type=int, default=95)
    ap.add_argument("--out", default=None, help="folder to keep the images and datasets in (default: a temporary one)")
    args = ap.parse_args(argv)
    r = run(args.spp, args.resolution, args.quality, Path(args.out) if args.out else None)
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
