from __future__ import annotations

import mitsuba as mi
import pytest

from airr.render.variant import ensure_variant


def test_variant_is_an_ad_mono_variant(mi_variant):
    assert mi_variant in ("llvm_ad_mono", "cuda_ad_mono")
    assert mi.variant() == mi_variant
    # a second call keeps what is set
    assert ensure_variant() == mi_variant


def test_unknown_variant_is_refused():
    with pytest.raises(ValueError, match="unsupported variant 'scalar_rgb'"):
        ensure_variant("scalar_rgb")


@pytest.mark.slow
def test_variant_can_be_chosen_by_environment(tmp_path):
    """AIRR_VARIANT picks the variant in a fresh process; an unknown one is refused there."""
    import os
    import subprocess
    import sys

    code = "import airr, mitsuba as mi; print(mi.variant())"
    env = dict(os.environ, AIRR_VARIANT="llvm_ad_mono")
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, cwd=tmp_path)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip().endswith("llvm_ad_mono")
    env["AIRR_VARIANT"] = "scalar_spectral"
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, cwd=tmp_path)
    assert out.returncode != 0
    assert "unsupported variant 'scalar_spectral'" in out.stderr
