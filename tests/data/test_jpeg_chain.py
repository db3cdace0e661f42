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


@pytest.mark.slow
def test_jpeg_and_16bit_fits_agree(tmp_path: Path):
    """The chain through the fit: the JPEG dataset's a and c_mm are the 16-bit one's.

    Shrunk (400 px, 16 spp renders; the fit's samples and steps cut): measured here
    a -4.5 % and c_mm -14 % from the truth for both encodings (at the full settings
    +3.6 % and +2.6 %, docs/real-captures.md), so the truth is checked loosely and the two
    encodings tightly (1.0 and 0.4 combined sigma measured).
    """
    import math

    from airr.bench.jpeg_chain import TRUTH, run_fit

    r = run_fit(spp=16, resolution=400, out=tmp_path, quick=True)
    a, b = r["linear16"], r["srgb8"]
    for res in (a, b):
        assert res.angles[0].a == pytest.approx(TRUTH["a"], rel=0.10)
        assert res.c_mm == pytest.approx(TRUTH["c_mm"], rel=0.25)
        assert res.c_mm_interval[0] < res.c_mm < res.c_mm_interval[1]
        assert res.angles[0].mu is not None or res.angles[0].mu_reason  # mu or why not
    sa = math.hypot(a.angles[0].a_stderr, b.angles[0].a_stderr)
    sc = math.hypot(a.c_mm_stderr, b.c_mm_stderr)
    assert abs(a.angles[0].a - b.angles[0].a) <= 3 * sa
    assert abs(a.c_mm - b.c_mm) <= 3 * sc
