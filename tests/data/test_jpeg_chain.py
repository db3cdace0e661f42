"""The 8-bit sRGB JPEG path of airr-ingest agrees with the 16-bit linear path on a render."""
from __future__ import annotations

from pathlib import Path

import pytest


@pytest.mark.slow
def test_jpeg_path_matches_16bit_within_uncertainty(tmp_path: Path):
    from airr.bench.jpeg_chain import run

    r = run(spp=16, resolution=400, out=tmp_path)
    a, b = r["linear16"], r["srgb8"]
    assert len(a["edges"]) == len(b["edges"]) == 4
    # the same render: JPEG compression and 8-bit codes (with the exact sRGB curve) must move
    # the mean MTF by less than the capture's own reported uncertainty (edge spread)
    assert abs(r["diff"]) <= r["err"], r
    assert 0.3 < a["mean_mtf"] < 0.9
