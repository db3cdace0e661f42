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
