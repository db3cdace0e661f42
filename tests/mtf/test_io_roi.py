"""Reading captures (16-bit PNG/TIFF, 8-bit with linearisation) and finding an edge ROI."""
from __future__ import annotations

import cv2
import numpy as np
import pytest

from airr.mtf import find_edge_roi, read_image, slanted_edge_mtf
from airr.mtf.io import srgb_to_linear
from tests.mtf._helpers import edge_image, truth_mtf50


@pytest.mark.parametrize("ext", ["png", "tif"])
def test_16_bit_files_round_trip(tmp_path, ext):
    img = edge_image((64, 80), 6.0, width_px=1.5)
    codes = np.round(img * 65535).astype(np.uint16)
    path = tmp_path / f"edge.{ext}"
    assert cv2.imwrite(str(path), codes)
    back = read_image(path)
    assert back.shape == (64, 80) and back.dtype == np.float64
    np.testing.assert_allclose(back, codes / 65535.0)
    np.testing.assert_array_equal(read_image(path, normalize=False), codes.astype(float))
    # the 16-bit file measures like the original
    assert slanted_edge_mtf(back).mtf50 == pytest.approx(truth_mtf50(6.0, 1.5), rel=5e-3)


def test_8_bit_srgb_and_gamma_linearisation(tmp_path):
    lin = np.linspace(0.0, 1.0, 256 * 16).reshape(64, 64)
    enc = np.where(lin <= 0.0031308, 12.92 * lin, 1.055 * lin ** (1 / 2.4) - 0.055)  # sRGB encoding
    path = tmp_path / "srgb.png"
    cv2.imwrite(str(path), np.round(enc * 255).astype(np.uint8))
    back = read_image(path, linearize="srgb")
    assert np.abs(back - lin).max() < 0.01  # 8-bit quantisation of the encoded values
    np.testing.assert_allclose(srgb_to_linear(np.array([0.0, 0.04045, 1.0])), [0.0, 0.04045 / 12.92, 1.0])
    gam = read_image(path, linearize=2.2)
    np.testing.assert_allclose(gam, (np.round(enc * 255) / 255) ** 2.2)


def test_colour_is_reduced_to_luminance(tmp_path):
    bgr = np.zeros((20, 20, 3), np.uint8)
    bgr[..., 1] = 255  # pure green
    path = tmp_path / "green.png"
    cv2.imwrite(str(path), bgr)
    np.testing.assert_allclose(read_image(path), 0.7152)


def test_read_image_refuses_bad_input(tmp_path):
    with pytest.raises(ValueError, match=r"read_image\(\): no such file"):
        read_image(tmp_path / "missing.png")
    bad = tmp_path / "bad.png"
    bad.write_bytes(b"not an image")
    with pytest.raises(ValueError, match=r"read_image\(\): OpenCV cannot read"):
        read_image(bad)
    good = tmp_path / "g.png"
    cv2.imwrite(str(good), np.zeros((16, 16), np.uint8))
    with pytest.raises(ValueError, match=r"linearize must be None, 'srgb' or a positive gamma; got 'rec709'"):
        read_image(good, linearize="rec709")
    with pytest.raises(ValueError, match=r"needs normalize=True"):
        read_image(good, linearize="srgb", normalize=False)


def _capture(angle_deg, shape=(480, 640), seed=0):
    """A tilted dark square on a grey card, blurred and noisy: a slanted-edge target."""
    h, w = shape
    y, x = np.mgrid[0:h, 0:w].astype(float)
    th = np.radians(angle_deg)
    u = (x - 380) * np.cos(th) + (y - 230) * np.sin(th)
    v = -(x - 380) * np.sin(th) + (y - 230) * np.cos(th)
    img = np.where((np.abs(u) < 120) & (np.abs(v) < 120), 0.15, 0.7)
    img = cv2.GaussianBlur(img, (0, 0), 1.0)
    return img + np.random.default_rng(seed).normal(0, 0.005, img.shape)


@pytest.mark.parametrize("angle_deg", [6.0, -10.0, 20.0])
def test_find_edge_roi_in_a_capture(angle_deg):
    img = _capture(angle_deg)
    roi = find_edge_roi(img)
    assert roi.size == 128
    crop = roi.crop(img)
    assert crop.shape == (128, 128)
    r = slanted_edge_mtf(crop)
    # the square's sides are at angle_deg from one of the axes
    assert abs(abs(r.edge_angle_deg) - abs(angle_deg)) < 0.2
    assert abs(roi.angle_deg) == pytest.approx(abs(r.edge_angle_deg), abs=1.0)
    assert r.warnings == []


def test_find_edge_roi_raises_without_an_edge():
    rng = np.random.default_rng(0)
    with pytest.raises(ValueError, match=r"find_edge_roi\(\): no straight edge"):
        find_edge_roi(rng.normal(0.5, 0.01, (200, 200)))
    with pytest.raises(ValueError, match=r"find_edge_roi\(\): size must be an integer of at least 16 px; got 8"):
        find_edge_roi(_capture(6.0), size=8)
    # an axis-aligned square has no slanted edge
    with pytest.raises(ValueError, match=r"no straight edge at 2 to 40 deg"):
        find_edge_roi(_capture(0.0))
