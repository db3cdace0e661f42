"""Cut the bundled ingest inputs (data/real/<session>/inputs) from the original photos.

    python scripts/make_real_inputs.py ORIGINALS_DIR [--session uec-2024-09-06] [--out DIR]

ORIGINALS_DIR holds the JPEGs of one session under the names of its table below
(``L<D>_a<angle>.jpg``; provenance and the lab's own names: data/real/<session>/README.md);
``--session`` picks the table (default uec-2024-09-06, the ten photos of 2024-09-06), ``--out``
the folder the crops go to (default data/real/<session>/inputs). Each photo is cropped to an
800 x 800 px window centred on its chart square and re-encoded as JPEG (quality 95) with its
EXIF kept (the focal length airr-ingest reads, and the orientation tag); the crops keep the
photos' own pixels (no resampling), so the pitch is the original's.

The window centres are in the upright photo's pixels (after its EXIF orientation, the frame
airr-ingest finds the square in and reports ``square_corners`` in); the window is cut from
the pixels as stored, so a photo stored on its side (the 2024-09-08 and 2024-09-11 ones carry
orientation 8) gives a crop that airr-ingest turns upright the same way. For orientation 1
(the 2024-09-06 photos) the two frames are the same. The centres are the square centres
airr-ingest found in the full photos (the mean of its ``square_corners``), except where the
table's comments say otherwise.
"""
from __future__ import annotations

import argparse
from pathlib import Path

from PIL import Image

#: session -> {file: (x, y) of the crop window's centre in the upright original photo (px)}
SESSIONS: dict[str, dict[str, tuple[int, int]]] = {
    # L30_a10: the centre of its three hand-picked ROIs
    "uec-2024-09-06": {
        "L15_a0.jpg": (2810, 2148), "L20_a0.jpg": (2796, 2142), "L25_a0.jpg": (2822, 2046),
        "L30_a0.jpg": (2834, 2084), "L30_a0_b.jpg": (2825, 1982), "L35_a0.jpg": (2819, 2055),
        "L40_a0.jpg": (2828, 2047), "L45_a0.jpg": (2809, 1987), "L30_a5.jpg": (2804, 1959),
        "L30_a10.jpg": (2850, 1940),
    },
    # L30_a5: the square airr.mtf.find_chart_square finds in the full photo (airr-ingest
    # then fails on it in the rectified window); L30_a10 ... L30_a20: the square it finds in an
    # 800 px window around (1990, 3170) (none in the full photos); L30_a25 (found there with a
    # wrong corner) and L30_a30 (not found): the middle of the square's sides, each side where
    # the smoothed photo's gradient across it is steepest. L30_a30's square is given by hand in
    # inputs/captures.yaml (square_corners, in this crop's pixels: a new centre moves them)
    "uec-2024-09-08": {
        "L25_a0.jpg": (1984, 3167), "L30_a0.jpg": (1984, 3169), "L35_a0.jpg": (1996, 3195),
        "L30_a5.jpg": (1993, 3166), "L30_a10.jpg": (2023, 3176), "L30_a15.jpg": (2037, 3178),
        "L30_a20.jpg": (1948, 3162), "L30_a25.jpg": (2046, 3178), "L30_a30.jpg": (2022, 3166),
    },
    "uec-2024-09-11": {
        "L15_a0.jpg": (1965, 3194), "L20_a0.jpg": (1942, 3185), "L25_a0.jpg": (2006, 3171),
        "L30_a0.jpg": (2001, 3183),
    },
}
DEFAULT_SESSION = "uec-2024-09-06"
#: the 2024-09-06 table (the script's only one before the others were added)
CENTRES = SESSIONS[DEFAULT_SESSION]
SIZE = 800
_EXIF_ORIENTATION = 0x0112


def stored_box(box: tuple[int, int, int, int], orientation: int,
               stored_size: tuple[int, int]) -> tuple[int, int, int, int]:
    """The box ``(x0, y0, x1, y1)`` of the stored pixels that shows ``box`` of the upright
    photo (edges in pixel units, x1 and y1 exclusive), for an EXIF orientation 1 ... 8
    (upright = the stored pixels turned as ``PIL.ImageOps.exif_transpose`` turns them);
    ``stored_size`` = (width, height) as stored."""
    w, h = stored_size
    u0, v0, u1, v1 = box
    # each orientation's map of an upright point (u, v) to the stored point (x, y)
    maps = {
        1: lambda u, v: (u, v),
        2: lambda u, v: (w - u, v),
        3: lambda u, v: (w - u, h - v),
        4: lambda u, v: (u, h - v),
        5: lambda u, v: (v, u),
        6: lambda u, v: (v, h - u),
        7: lambda u, v: (w - v, h - u),
        8: lambda u, v: (w - v, u),
    }
    if orientation not in maps:
        raise ValueError(f"EXIF orientation {orientation!r} is not one of 1 ... 8")
    xa, ya = maps[orientation](u0, v0)
    xb, yb = maps[orientation](u1, v1)
    return min(xa, xb), min(ya, yb), max(xa, xb), max(ya, yb)


def main(src: str, session: str = DEFAULT_SESSION, out: str | None = None) -> None:
    if session not in SESSIONS:
        raise SystemExit(f"unknown session {session!r}; known: {', '.join(SESSIONS)}")
    dest = Path(out) if out is not None else Path(__file__).resolve().parents[1] / "data/real" / session / "inputs"
    dest.mkdir(parents=True, exist_ok=True)
    for name, (cx, cy) in SESSIONS[session].items():
        with Image.open(Path(src) / name) as im:
            orientation = int(im.getexif().get(_EXIF_ORIENTATION, 1) or 1)
            x0, y0 = cx - SIZE // 2, cy - SIZE // 2
            box = stored_box((x0, y0, x0 + SIZE, y0 + SIZE), orientation, im.size)
            crop = im.crop(box)
            crop.save(dest / name, quality=95, subsampling=0, exif=im.info.get("exif", b""))
        turned = "" if orientation == 1 else f" (EXIF orientation {orientation}: stored pixels {box[:2]})"
        print(f"{name}: crop origin ({x0}, {y0}){turned} -> {dest / name}")


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("originals", help="folder with the session's original JPEGs")
    parser.add_argument("--session", default=DEFAULT_SESSION, choices=sorted(SESSIONS))
    parser.add_argument("--out", default=None, help="folder for the crops (default data/real/<session>/inputs)")
    args = parser.parse_args()
    main(args.originals, args.session, args.out)
