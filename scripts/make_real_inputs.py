"""Cut the bundled ingest inputs (data/real/uec-2024-09-06/inputs) from the original photos.

    python scripts/make_real_inputs.py ORIGINALS_DIR

ORIGINALS_DIR holds the ten JPEGs of the uec-2024-09-06 session (provenance:
data/real/uec-2024-09-06/README.md). Each photo is cropped to an 800 x 800 px window
centred on its chart square and re-encoded as JPEG (quality 95) with its EXIF kept (the
focal length airr-ingest reads); the crops keep the photos' own pixels (no resampling), so the
pitch is the original's. The window centres are the square centres airr-ingest found in the
full photos (L30_a10: the centre of its three hand-picked ROIs).
"""
from __future__ import annotations

import sys
from pathlib import Path

from PIL import Image

#: file -> (x, y) of the crop window's centre in the original photo (px)
CENTRES = {
    "L15_a0.jpg": (2810, 2148), "L20_a0.jpg": (2796, 2142), "L25_a0.jpg": (2822, 2046),
    "L30_a0.jpg": (2834, 2084), "L30_a0_b.jpg": (2825, 1982), "L35_a0.jpg": (2819, 2055),
    "L40_a0.jpg": (2828, 2047), "L45_a0.jpg": (2809, 1987), "L30_a5.jpg": (2804, 1959),
    "L30_a10.jpg": (2850, 1940),
}
SIZE = 800


def main(src: str) -> None:
    out = Path(__file__).resolve().parents[1] / "data/real/uec-2024-09-06/inputs"
    out.mkdir(parents=True, exist_ok=True)
    for name, (cx, cy) in CENTRES.items():
        with Image.open(Path(src) / name) as im:
            x0, y0 = cx - SIZE // 2, cy - SIZE // 2
            crop = im.crop((x0, y0, x0 + SIZE, y0 + SIZE))
            crop.save(out / name, quality=95, subsampling=0, exif=im.info.get("exif", b""))
        print(f"{name}: crop origin ({x0}, {y0}) -> {out / name}")


if __name__ == "__main__":
    main(sys.argv[1])
