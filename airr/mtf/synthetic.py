"""Analytic slanted edges: exact pixel values and their MTF along the edge normal.

The ground truth of the MTF tests and benchmarks (docs/design-notes.md, section 5). An edge blurred by a
line spread function (LSF) ``l(d)`` along its normal has the edge spread function
``e(d) = integral of l`` and a pixel (a unit square, box filter) records the integral of
``e`` over its area. Along the normal the pixel box projects onto two boxes of widths
``cos(phi)`` and ``sin(phi)``, so the MTF along the normal is exactly::

    T(f) = L(f) * sinc(f cos phi) * sinc(f sin phi)        (sinc = numpy's, f in cycles/px)

with ``L`` the Fourier transform of the LSF. Three LSFs are provided:

* ``"gaussian"`` (``width_px`` = sigma): ``L(f) = exp(-2 pi^2 sigma^2 f^2)``;
* ``"sinc2"`` (``l ~ sinc^2(d / w)``, the heavy 1/d^2 tails of the retroreflector's
  diffraction lobe): ``L(f) = max(0, 1 - |f| w)``;
* ``"exponential"`` (``l ~ exp(-|d| / b)``): ``L(f) = 1 / (1 + (2 pi b f)^2)``.

Frame: the image's row ``i`` and column ``j`` have centres at ``y = i`` and ``x = j`` (pixel
``[j - 1/2, j + 1/2] x [i - 1/2, i + 1/2]``). A near-vertical edge at ``angle_deg`` from the
column axis has the normal ``n = (cos phi, -sin phi)`` and the signed distance
``d = (x - x_c) cos phi - (y - y_c) sin phi``; the bright side is ``d > 0``. A
near-horizontal edge is the transpose.
"""
from __future__ import annotations

import math

import numpy as np
from scipy import optimize, special

__all__ = ["edge_image", "edge_mtf_truth", "edge_mtf_crossing", "PSF_KINDS"]

PSF_KINDS = ("gaussian", "sinc2", "exponential")


def _check_psf(api: str, psf: str, width_px: float) -> None:
    if psf not in PSF_KINDS:
        raise ValueError(f"{api}: unknown psf {psf!r}; allowed: {', '.join(PSF_KINDS)}.")
    if not (math.isfinite(width_px) and width_px > 0):
        raise ValueError(f"{api}: width_px must be a positive finite number; got {width_px!r}.")


def _esf(d: np.ndarray, psf: str, w: float) -> np.ndarray:
    """Edge spread function (0 to 1) at normal distance ``d`` (px)."""
    if psf == "gaussian":
        return special.ndtr(d / w)
    if psf == "exponential":
        half = 0.5 * np.exp(-np.abs(d) / w)
        return np.where(d >= 0, 1.0 - half, half)
    # sinc2: l(d) = sinc^2(d/w)/w, e(d) = 1/2 + (Si(2 pi s) - sin^2(pi s)/(pi s)) / pi, s = d/w
    s = np.asarray(d / w, dtype=float)
    si, _ = special.sici(2.0 * np.pi * s)
    ps = np.pi * s
    with np.errstate(invalid="ignore", divide="ignore"):
        tail = np.where(np.abs(ps) > 1e-12, np.sin(ps) ** 2 / np.where(ps == 0, 1.0, ps), 0.0)
    return 0.5 + (si - tail) / np.pi


def _gauss_pixel_rows(x: np.ndarray, y: np.ndarray, cos_p: float, sin_p: float, sigma: float,
                      xc: float, yc: float, nodes: int) -> np.ndarray:
    """Pixel integrals of Phi(d / sigma): x analytically, y by Gauss-Legendre quadrature."""
    t, wts = np.polynomial.legendre.leggauss(nodes)
    # G(u) = u Phi(u) + phi(u) is the antiderivative of Phi.
    def big_g(u: np.ndarray) -> np.ndarray:
        return u * special.ndtr(u) + np.exp(-0.5 * u * u) / math.sqrt(2.0 * math.pi)

    out = np.zeros((y.size, x.size))
    for tk, wk in zip(t, wts):
        yy = y[:, None] + 0.5 * tk
        base = -(yy - yc) * sin_p
        u1 = ((x[None, :] + 0.5 - xc) * cos_p + base) / sigma
        u0 = ((x[None, :] - 0.5 - xc) * cos_p + base) / sigma
        out += 0.5 * wk * (sigma / cos_p) * (big_g(u1) - big_g(u0))
    return out


def _generic_pixels(x: np.ndarray, y: np.ndarray, cos_p: float, sin_p: float, psf: str, w: float,
                    xc: float, yc: float, nodes: int) -> np.ndarray:
    """Pixel integrals of the ESF by tensor Gauss-Legendre quadrature over the pixel."""
    t, wts = np.polynomial.legendre.leggauss(nodes)
    out = np.zeros((y.size, x.size))
    for ty, wy in zip(t, wts):
        dy = -(y[:, None] + 0.5 * ty - yc) * sin_p
        for tx, wx in zip(t, wts):
            d = (x[None, :] + 0.5 * tx - xc) * cos_p + dy
            out += 0.25 * wy * wx * _esf(d, psf, w)
    return out


def edge_image(
    shape: tuple[int, int] = (128, 128),
    angle_deg: float = 5.0,
    *,
    width_px: float = 1.0,
    psf: str = "gaussian",
    low: float = 0.1,
    high: float = 0.9,
    orientation: str = "vertical",
    offset_px: float = 0.0,
    noise_std: float = 0.0,
    rng: np.random.Generator | int | None = None,
    nodes: int = 24,
) -> np.ndarray:
    """Exact pixel values of a blurred straight edge (see the module docstring for the frame).

    Args:
        shape: ``(H, W)`` in pixels.
        angle_deg: angle between the edge and the column axis (vertical orientation) or the
            row axis (horizontal orientation), degrees; the sign sets the slant direction.
        width_px: LSF width in pixels (sigma, ``w`` or ``b`` for the three ``psf`` kinds).
        psf: ``"gaussian"``, ``"sinc2"`` or ``"exponential"``.
        low, high: levels of the dark and bright sides; ``low > high`` flips the polarity.
        orientation: ``"vertical"`` (edge crosses every row) or ``"horizontal"``.
        offset_px: shift of the edge from the image centre along its normal, pixels.
        noise_std: standard deviation of additive Gaussian noise, in image units.
        rng: generator or seed for the noise.
        nodes: Gauss-Legendre nodes per pixel axis (24 gives ~1e-12 for the Gaussian edge).

    Returns:
        ``(H, W)`` float64 image.

    Raises:
        ValueError: for an unknown ``psf`` or ``orientation``, or a non-positive width.
    """
    api = "airr.mtf.edge_image()"
    _check_psf(api, psf, width_px)
    if orientation not in ("vertical", "horizontal"):
        raise ValueError(f"{api}: orientation must be 'vertical' or 'horizontal'; got {orientation!r}.")
    h, w = (shape[1], shape[0]) if orientation == "horizontal" else (shape[0], shape[1])
    phi = math.radians(angle_deg)
    cos_p, sin_p = math.cos(phi), math.sin(phi)
    x = np.arange(w, dtype=float)
    y = np.arange(h, dtype=float)
    # The centre is moved along the normal by offset_px.
    xc = (w - 1) / 2.0 + offset_px * cos_p
    yc = (h - 1) / 2.0 - offset_px * sin_p
    if psf == "gaussian":
        e = _gauss_pixel_rows(x, y, cos_p, sin_p, width_px, xc, yc, nodes)
    else:
        e = _generic_pixels(x, y, cos_p, sin_p, psf, width_px, xc, yc, max(nodes, 16))
    img = low + (high - low) * e
    if orientation == "horizontal":
        img = img.T.copy()
    if noise_std > 0:
        gen = rng if isinstance(rng, np.random.Generator) else np.random.default_rng(rng)
        img = img + gen.normal(0.0, noise_std, img.shape)
    return img


def edge_mtf_truth(
    frequencies: np.ndarray,
    angle_deg: float,
    *,
    width_px: float = 1.0,
    psf: str = "gaussian",
) -> np.ndarray:
    """The exact MTF along the edge normal of :func:`edge_image` (noise-free, infinite ROI).

    Args:
        frequencies: ``(K,)`` spatial frequencies in cycles per pixel.
        angle_deg: the edge angle of the image, degrees.
        width_px: LSF width in pixels (see :func:`edge_image`).
        psf: ``"gaussian"``, ``"sinc2"`` or ``"exponential"``.

    Returns:
        ``(K,)`` MTF values (1 at f = 0).
    """
    _check_psf("airr.mtf.edge_mtf_truth()", psf, width_px)
    f = np.abs(np.asarray(frequencies, dtype=float))
    phi = math.radians(angle_deg)
    pixel = np.sinc(f * math.cos(phi)) * np.sinc(f * math.sin(phi))
    if psf == "gaussian":
        lsf = np.exp(-2.0 * np.pi**2 * width_px**2 * f**2)
    elif psf == "sinc2":
        lsf = np.clip(1.0 - f * width_px, 0.0, None)
    else:
        lsf = 1.0 / (1.0 + (2.0 * np.pi * width_px * f) ** 2)
    return np.abs(lsf * pixel)


def edge_mtf_crossing(
    angle_deg: float,
    *,
    width_px: float = 1.0,
    psf: str = "gaussian",
    level: float = 0.5,
) -> float:
    """Frequency (cycles/px) where :func:`edge_mtf_truth` first falls to ``level`` (MTF50 for 0.5).

    Raises:
        ValueError: if ``level`` is not in (0, 1), or the truth does not reach it below
            1 cycle/pixel.
    """
    api = "airr.mtf.edge_mtf_crossing()"
    if not 0.0 < level < 1.0:
        raise ValueError(f"{api}: level must be in (0, 1); got {level!r}.")

    def gap(f: float) -> float:
        return float(edge_mtf_truth(np.array([f]), angle_deg, width_px=width_px, psf=psf)[0]) - level

    if gap(1.0) > 0:
        raise ValueError(f"{api}: the MTF stays above {level} up to 1 cycle/px; got width_px={width_px!r}.")
    return float(optimize.brentq(gap, 0.0, 1.0, xtol=1e-14))
