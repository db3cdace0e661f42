"""The 8-bit sRGB JPEG path of airr-ingest agrees with the 16-bit linear path on a render."""
from __future__ import annotations

import importlib.util
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]


@pytest.mark.slow
def test_jpeg_path_matches_16bit_within_uncertainty(tmp_path: Path):
    spec = importlib.util.spec_from_file_location("jpeg_chain", REPO / "benchmarks/jpeg_chain.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    r = mod.run(spp=16, resolution=400, out=tmp_path)
    a, b = r["linear16"], r["srgb8"]
    assert len(a["edges"]) == len(b["edges"]) == 4
    # the same render: JPEG compression and 8-bit codes (with the exact sRGB curve) must move
    # the mean MTF by less than the capture's own reported uncertainty (edge spread)
    assert abs(r["diff"]) <= r["err"], r
    assert 0.3 < a["mean_mtf"] < 0.9
