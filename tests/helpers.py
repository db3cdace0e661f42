"""Test helpers shared across the suite (kept in one place)."""
from __future__ import annotations

import pathlib
from typing import Callable

import numpy as np

DUMP_DIR = pathlib.Path(__file__).resolve().parents[1] / "test-artifacts"


def central_difference(f: Callable[[float], float], x: float, h: float) -> float:
    """(f(x + h) - f(x - h)) / 2h."""
    return (f(x + h) - f(x - h)) / (2.0 * h)


def relative_error(value: float, reference: float, floor: float) -> float:
    """|value - reference| / max(|reference|, floor)."""
    return abs(value - reference) / max(abs(reference), floor)


def dump_images(name: str, **images) -> pathlib.Path:
    """Saves arrays to test-artifacts/NAME.npz (for a failing render test) and returns the path."""
    DUMP_DIR.mkdir(exist_ok=True)
    path = DUMP_DIR / f"{name}.npz"
    np.savez_compressed(path, **{k: np.asarray(v) for k, v in images.items()})
    return path


def edge_crossings(img: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Per-row sub-pixel column where a dark-to-bright (left to right) edge crosses the
    level halfway between the row-averaged dark and bright plateaus.

    Returns:
        (rows, cols) of the rows where a crossing was found.
    """
    h, w = img.shape
    lo = np.median(img[:, : w // 8])
    hi = np.median(img[:, -w // 8 :])
    mid = 0.5 * (lo + hi)
    rows, cols = [], []
    for r in range(h):
        line = np.convolve(img[r], np.ones(3) / 3.0, mode="same")
        idx = np.nonzero((line[:-1] < mid) & (line[1:] >= mid))[0]
        idx = idx[(idx > 1) & (idx < w - 3)]
        if len(idx) == 0:
            continue
        i = idx[np.argmin(np.abs(idx - w / 2))]
        frac = (mid - line[i]) / (line[i + 1] - line[i])
        rows.append(r)
        cols.append(i + frac)
    return np.asarray(rows, float), np.asarray(cols, float)
