"""Eq. 8's bright region and luminance ratio (airr.render.luminance)."""
from __future__ import annotations

import numpy as np
import pytest
import torch

import airr
from airr.reduced import luminance_factor, render_midair_analytic
from airr.render import DEFAULT_MARGIN_MM, bright_mask, luminance_ratio


def _edge(n: int, lo: float = 0.1, hi: float = 1.0) -> np.ndarray:
    img = np.full((n, n), lo)
    img[:, n // 2 :] = hi
    return img


def test_bright_region_is_the_bright_side_past_the_margin_and_the_border_is_no_edge():
    src = _edge(64)
    mask = bright_mask(src, 0.1, 1.0)
    cols = np.flatnonzero(mask.any(axis=0))
    # the first bright column is 32; the distance to the dark column 31 reaches 1 mm at column 41
    assert cols.min() == 41 and cols.max() == 63
    assert mask[:, 41:].all() and not mask[:, :41].any()  # every row, up to the view's border
    assert bright_mask(src, 0.1, 0.0)[:, 32:].all()  # margin 0: the whole bright side


def test_ratio_known_answer_arrays_and_tensors_and_its_gradient():
    src = _edge(32)
    mask = bright_mask(src, 0.4, 1.0)
    assert luminance_ratio(0.2 * src, src, mask) == pytest.approx(0.2)
    assert isinstance(luminance_ratio(0.2 * src, src, mask), float)
    # without a mask: the region is computed from the source view
    assert luminance_ratio(0.2 * src, src, pixel_pitch_mm=0.4, margin_mm=1.0) == pytest.approx(0.2)
    mid = torch.tensor(0.2 * src, requires_grad=True)
    r = luminance_ratio(mid, torch.as_tensor(src), torch.as_tensor(mask))
    assert isinstance(r, torch.Tensor) and r.dtype == torch.float64
    r.backward()
    assert mid.grad[~torch.as_tensor(mask)].abs().sum() == 0
    assert mid.grad[torch.as_tensor(mask)] == pytest.approx(torch.full((int(mask.sum()),), 1 / (mask.sum() * 1.0)))


def test_ratio_of_a_blurred_image_depends_on_the_margin():
    """The sinc² tails: the ratio approaches the no-blur factor from below as the margin
    grows (figures quoted in the module docstring; reduced model, deterministic)."""
    scene = airr.SceneConfig(floating_distance_mm=50.0, retroreflector_distance_mm=400.0, image_size_mm=12.8,
                             resolution=128, dark_level=0.1)
    img = render_midair_analytic(scene, 1400.0, 0.5, 0.85).detach().numpy()
    src = airr.render_source(scene).numpy()
    factor = luminance_factor(scene, 0.85)
    deficit = {m: 1 - luminance_ratio(img, src, pixel_pitch_mm=scene.pixel_pitch_mm, margin_mm=m) / factor
               for m in (0.5, DEFAULT_MARGIN_MM, 5.0)}
    assert 0 < deficit[5.0] < deficit[2.0] < deficit[0.5]
    assert deficit[0.5] == pytest.approx(0.021, abs=0.002)
    assert deficit[2.0] == pytest.approx(0.008, abs=0.001)
    assert deficit[5.0] == pytest.approx(0.003, abs=0.001)


def test_bad_input():
    src = _edge(32)
    mask = bright_mask(src, 0.4, 1.0)
    with pytest.raises(ValueError, match=r"airr.render.bright_mask\(\): the source view has no contrast"):
        bright_mask(np.ones((32, 32)), 0.2, 1.0)
    with pytest.raises(ValueError, match=r"no bright pixel lies 100.0 mm from the edge; lower margin_mm"):
        bright_mask(src, 0.2, 100.0)
    with pytest.raises(ValueError, match=r"pixel_pitch_mm must be a positive finite number; got -1"):
        bright_mask(src, -1, 1.0)
    with pytest.raises(ValueError, match=r"margin_mm must be a finite number >= 0; got -0.5"):
        bright_mask(src, 0.2, -0.5)
    with pytest.raises(ValueError, match=r"must be 2-D \(H, W\); got shape \(2, 32, 32\)"):
        bright_mask(np.stack([src, src]), 0.2, 1.0)
    with pytest.raises(ValueError, match=r"has NaN or Inf"):
        bright_mask(np.full((32, 32), np.nan), 0.2, 1.0)
    api = r"airr.render.luminance_ratio\(\): "
    with pytest.raises(ValueError, match=api + "pass mask=, or pixel_pitch_mm="):
        luminance_ratio(src, src)
    with pytest.raises(ValueError, match=api + r"midair, source and mask must be \(H, W\) of one shape"):
        luminance_ratio(src[:16], src, mask)
    with pytest.raises(ValueError, match=api + "the mask is empty"):
        luminance_ratio(src, src, np.zeros_like(mask))
    with pytest.raises(ValueError, match=api + "the source view is 0.0 over the mask; it must be > 0"):
        luminance_ratio(torch.as_tensor(src), torch.zeros(32, 32, dtype=torch.float64), mask)
