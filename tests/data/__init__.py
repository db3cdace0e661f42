"""Tests of airr.data (manifest, loader, synthesiser) and the airr-synth app.

Helpers shared by these tests live here: :func:`write_png` and :func:`write_dataset` build
tiny hand-written datasets in a temporary folder.
"""
from __future__ import annotations

import pathlib
from typing import Any

import cv2
import numpy as np
import yaml

#: The tiny scene the hand-written datasets use: 8x8 pixels of 0.1 mm.
TINY_SCENE = {"resolution": 8, "image_size_mm": 0.8}


def write_png(path: pathlib.Path, codes: np.ndarray) -> pathlib.Path:
    """Writes integer codes (uint8 or uint16 array) as a PNG; returns the path."""
    assert cv2.imwrite(str(path), codes), path
    return path


def edge_codes(n: int = 8, dark: int = 6000, bright: int = 60000, dtype=np.uint16) -> np.ndarray:
    """A vertical dark|bright edge, n x n codes."""
    img = np.full((n, n), dark, dtype=dtype)
    img[:, n // 2 :] = bright
    return img


def tiny_entries() -> list[dict[str, Any]]:
    """Manifest entries of a valid tiny dataset (files written by :func:`write_dataset`)."""
    entries: list[dict[str, Any]] = [
        {"file": "src_00.png", "kind": "source", "observation_angle_deg": 0},
        {"file": "src_10.png", "kind": "source", "observation_angle_deg": 10, "floating_distance_mm": 50},
        {"file": "mid_050_00.png", "kind": "midair", "floating_distance_mm": 50, "observation_angle_deg": 0},
        {"file": "mid_100_00.png", "kind": "midair", "floating_distance_mm": 100, "observation_angle_deg": 0},
        {"file": "mid_050_10.png", "kind": "midair", "floating_distance_mm": 50, "observation_angle_deg": 10},
    ]
    for e in entries:
        e["pixel_pitch_mm"] = 0.1
    return entries


def write_dataset(
    root: pathlib.Path,
    entries: list[dict[str, Any]] | None = None,
    *,
    scene: dict[str, Any] | None = None,
    extra: dict[str, Any] | None = None,
    image_defaults: dict[str, Any] | None = None,
    missing: tuple[str, ...] = (),
) -> pathlib.Path:
    """Writes manifest.yaml, and a 16-bit edge PNG for every entry's file that does not exist
    yet (except those named in ``missing``)."""
    root.mkdir(parents=True, exist_ok=True)
    entries = tiny_entries() if entries is None else entries
    for e in entries:
        f = e.get("file") if isinstance(e, dict) else None
        if isinstance(f, str) and f not in missing and not (root / f).exists():
            write_png(root / f, edge_codes())
    doc: dict[str, Any] = {
        "version": 1,
        "scene": dict(TINY_SCENE if scene is None else scene),
        "images": entries,
    }
    if image_defaults is not None:
        doc["image_defaults"] = image_defaults
    doc.update(extra or {})
    (root / "manifest.yaml").write_text(yaml.safe_dump(doc, sort_keys=False))
    return root
