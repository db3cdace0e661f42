"""What the stray paths do to the MTF, measured with a stated noise floor.

With ``stray_paths=True`` the integrator traces every path (``airr.render.integrator``); its
expected image splits into three parts, by which sheet component the path uses:

* **I**, the image-forming path (beam splitter T, retro lobe, beam splitter R): the render
  with ``stray_paths=False``;
* **G**, the surface-reflection ghost: every path that never uses the retro lobe, i.e. the
  sheet's GGX surface term f_R (and beam-splitter-only paths). With ``mu = 0`` the retro
  lobe has zero weight and the BSDF samples only the surface, so the stray-path render at
  ``mu = 0`` estimates G alone, efficiently. f_R does not depend on mu, so this is G at any mu;
* **B**, the other beam-splitter branch: retro paths other than I (camera -> beam splitter R
  -> sheet -> beam splitter T -> source). It forms a second mid-air image where the
  reflected camera ray reaches the sheet (oblique views); at 0 degrees it is empty.

The stray-path render is far noisier than I (its beam-splitter choices are random), so its
MTF against I's is dominated by Monte Carlo noise. :func:`surface_reflection_effect` instead
measures G's effect with **common random numbers**: for each seed k it renders I_k and G_k
and takes Delta_k(f) = MTF(I_k + G_k) - MTF(I_k), so I_k's own noise cancels to first order
and only the (small) ghost's noise is left; the effect is the mean of Delta_k over seeds and
its noise floor the standard error of that mean, both per frequency.
:func:`stray_path_effect` measures the whole stray render (I + G + B) against I, averaging
images over seeds, with the floor from the spread of two halves: it is what resolves B.
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from airr._cache import LRUCache
from airr._stats import standard_error
from airr.mtf import band_frequencies, mean_mtf, mtf_on_grid
from airr.render.api import render_midair, render_source
from airr.render.luminance import DEFAULT_MARGIN_MM, bright_mask, luminance_ratio
from airr.scene import SceneConfig

__all__ = [
    "GHOST_SEED_OFFSET",
    "SURFACE_GHOST_SPP",
    "StrayEffect",
    "stray_path_effect",
    "surface_ghost",
    "surface_ghost_ratio",
    "smooth_ghost",
    "surface_reflection_effect",
]

#: The ghost renders use seed + this offset, so that they share no samples with I's.
GHOST_SEED_OFFSET = 100_000
#: Samples per pixel of the ghost render behind :func:`surface_ghost_ratio`: the ghost is a
#: smooth veil, so few samples give its ratio to a small fraction of the image's ratio at
#: 64² px (the seeds' spread it was chosen from: docs/benchmarks.md, "Figures behind the
#: other modules' docstrings").
SURFACE_GHOST_SPP = 64


def surface_ghost(scene: SceneConfig, *, spp: int, seed: int, source: Any = None) -> np.ndarray:
    """G, the sheet's surface-reflection ghost alone (the stray-path render at mu = 0).

    f_R does not depend on (a, c_mm, mu), and at mu = 0 the sheet samples only its surface,
    so this is the ghost that adds to the image-forming render I at any parameters.

    Args:
        scene: the scene (its ``stray_paths`` is ignored: G is always the stray render).
        spp: samples per pixel (>= 1).
        seed: Monte Carlo seed (>= 0); pass seed + :data:`GHOST_SEED_OFFSET` to keep it apart
            from an image-forming render's samples.
        source: texels the display shows instead of the scene's source (``render_midair``'s
            ``source``), or None.

    Returns:
        (resolution, resolution) float64 image, the layout and units of ``render_midair``.

    Raises:
        ValueError: for an MMAP scene (its plate's surface reflection is not modelled; at
            mu = 0 its stray render would be the direct light, not a ghost).
    """
    if scene.device != "airr":
        raise ValueError(
            f"airr.render.stray.surface_ghost(): device={scene.device!r} is not allowed; allowed: 'airr' "
            "(the MMAP's surface reflection is not modelled)."
        )
    return render_midair(scene.replace(stray_paths=True), 600.0, 0.2, 0.0, spp=spp, seed=seed,
                         source=source).numpy().astype(np.float64)


#: Degree of the 2D polynomial :func:`smooth_ghost` fits to a ghost render.
GHOST_POLY_DEGREE = 3
#: :func:`smooth_ghost` keeps the render as it is when the polynomial leaves more than this
#: times the render's own noise variance (structure the polynomial cannot follow).
GHOST_EXCESS_LIMIT = 1.1


@dataclass(frozen=True)
class SmoothedGhost:
    """A ghost render with its Monte Carlo noise removed (:func:`smooth_ghost`).

    Attributes:
        image: ``(H, W)`` the smooth ghost (the polynomial), or the render where it did not fit.
        smoothed: whether ``image`` is the polynomial.
        excess: the polynomial's residual variance over the render's noise variance (1: the
            residual is the noise alone).
    """

    image: np.ndarray
    smoothed: bool
    excess: float
    #: the render's per-pixel Monte Carlo noise variance (half the mean squared difference of
    #: neighbouring pixels); the polynomial's own error is that noise projected on its basis
    noise_variance: float = 0.0
    degree: int = GHOST_POLY_DEGREE

    def error_draws(self, draws: int, seed: int = 0) -> np.ndarray:
        """``(draws, H, W)`` draws of the smooth ghost's error from its render's noise.

        The polynomial is a linear least-squares fit, so its error is the render's noise
        projected on the polynomial basis: white noise of :attr:`noise_variance` projected
        the same way has the same distribution. Zeros where the render was kept as it is
        (its noise is then a fixed pattern, not modelled here) or has no noise.
        """
        h, w = self.image.shape
        if not self.smoothed or self.noise_variance <= 0.0 or draws < 1:
            return np.zeros((max(int(draws), 0), h, w))
        basis = _poly_basis(h, w, self.degree)
        q, _ = np.linalg.qr(basis)
        rng = np.random.default_rng(seed)
        noise = rng.standard_normal((int(draws), h * w)) * math.sqrt(self.noise_variance)
        return ((noise @ q) @ q.T).reshape(int(draws), h, w)


def _poly_basis(h: int, w: int, degree: int) -> np.ndarray:
    """``(h w, n)`` the 2D monomials of total degree <= ``degree`` on [-1, 1]^2 (row-major pixels)."""
    y, x = np.mgrid[0:h, 0:w]
    x, y = 2.0 * x / (w - 1) - 1.0, 2.0 * y / (h - 1) - 1.0
    return np.stack([(x**i * y**j).ravel() for i in range(degree + 1) for j in range(degree + 1 - i)], axis=1)


def smooth_ghost(ghost: np.ndarray, degree: int = GHOST_POLY_DEGREE) -> SmoothedGhost:
    """The ghost as the smooth veil it is: a least-squares 2D polynomial through its render.

    The surface ghost is the display's reflection in the sheet's rough surface, a broad veil
    across the field (a gentle ramp, no step at the edge). A render of it is mostly Monte
    Carlo noise, and a fit that adds the render to every model image compares the captures
    with a fixed noise pattern its weights do not know, which biased a and c_mm on
    noise-free captures. The polynomial keeps the veil and drops the noise (the figures:
    docs/benchmarks.md, "Figures behind the other modules' docstrings").

    The check: the render's noise variance is half the mean squared difference of
    neighbouring pixels (the veil is flat at that scale); if the polynomial's residual
    variance exceeds it by more than :data:`GHOST_EXCESS_LIMIT`, the ghost has structure the
    polynomial cannot follow (a sharp reflection) and the render is returned as it is.

    Args:
        ghost: ``(H, W)`` a ghost render (:func:`surface_ghost`).
        degree: the polynomial's total degree (>= 0).

    Returns:
        :class:`SmoothedGhost`.
    """
    g = np.asarray(ghost, dtype=np.float64)
    if g.ndim != 2 or min(g.shape) < 4:
        raise ValueError(f"smooth_ghost: expected an (H, W) image of at least 4x4 px, got shape {g.shape}")
    if degree < 0:
        raise ValueError(f"smooth_ghost: degree must be >= 0, got {degree}")
    h, w = g.shape
    basis = _poly_basis(h, w, degree)
    coef, *_ = np.linalg.lstsq(basis, g.ravel(), rcond=None)
    fit = (basis @ coef).reshape(g.shape)
    resid = float(np.mean((g - fit) ** 2)) * g.size / max(g.size - basis.shape[1], 1)
    noise = 0.25 * (float(np.mean(np.diff(g, axis=0) ** 2)) + float(np.mean(np.diff(g, axis=1) ** 2)))
    if noise <= 0.0:  # a noise-free (e.g. constant) ghost: nothing to remove
        return SmoothedGhost(g, False, 1.0 if resid <= 0.0 else math.inf, 0.0, degree)
    excess = resid / noise
    if excess > GHOST_EXCESS_LIMIT:
        return SmoothedGhost(g, False, excess, noise, degree)
    return SmoothedGhost(fit, True, excess, noise, degree)


#: Surface-ghost shares of Eq. 8 by scene, source view, mask, spp and seed (floats: one per
#: fit point; bounded so that a process fitting many datasets does not grow it forever).
_GHOST_RATIOS: LRUCache[float] = LRUCache(256)


def surface_ghost_ratio(
    scene: SceneConfig,
    source_view: np.ndarray,
    mask: np.ndarray,
    *,
    spp: int = SURFACE_GHOST_SPP,
    seed: int = GHOST_SEED_OFFSET,
) -> float:
    """The surface ghost's share of Eq. 8: mean(G[mask]) / mean(source_view[mask]).

    The luminance ratio is linear in the image, so a capture's ratio is the image-forming
    ratio plus this. The share is largest at 0 deg and short distances and small off axis
    (docs/benchmarks.md, "Notebooks and the model-term ablation"). It is a broad veil, only a
    little brighter on the edge's bright side than on its dark side, so it does not cancel
    in a bright-side ratio.
    Cached per (scene, view, mask, spp, seed): the fit asks for it at every step of stage 3.

    Args:
        scene: the scene of the capture (angle, distance, grid).
        source_view: (H, W) direct view of the source on the same grid (Eq. 8's denominator).
        mask: (H, W) bool bright region (:func:`airr.render.bright_mask`).
        spp, seed: of the ghost render.

    Returns:
        The ghost's luminance ratio (float, >= 0).
    """
    src = np.asarray(source_view.detach().cpu().numpy() if hasattr(source_view, "detach") else source_view, np.float64)
    m = np.asarray(mask.detach().cpu().numpy() if hasattr(mask, "detach") else mask, bool)
    key = (scene.replace(stray_paths=False).key(), hash(src.tobytes()), hash(m.tobytes()), int(spp), int(seed))
    return _GHOST_RATIOS.get_or_build(
        key, lambda: float(luminance_ratio(surface_ghost(scene, spp=int(spp), seed=int(seed)), src, m))
    )


@dataclass
class StrayEffect:
    """The MTF and luminance effect of a stray-path term, with its Monte Carlo floor.

    Attributes:
        term: what was added (``surface reflection`` or ``stray paths``).
        frequencies: ``(K,)`` the band's frequencies, 0 <= f <= f_max (lp/mm).
        delta: ``(K,)`` MTF(with the term) - MTF(without) (estimate).
        delta_se: ``(K,)`` its standard error.
        max_abs_delta: max over the band of |delta|.
        noise_floor: max over the band of ``delta_se`` (one standard error).
        d_mean: change of the mean MTF over 0 < f <= f_max; ``d_mean_se`` its standard error.
        luminance_change: relative change of the luminance ratio (Eq. 8, default bright
            region); ``luminance_change_se`` its standard error.
        seeds: the seeds used; ``spp``: spp of the image-forming renders; ``term_spp``: of
            the term's renders (per seed).
        wall_time_s: time of the renders and MTFs.
    """

    term: str
    frequencies: np.ndarray
    delta: np.ndarray
    delta_se: np.ndarray
    d_mean: float
    d_mean_se: float
    luminance_change: float
    luminance_change_se: float
    seeds: tuple[int, ...]
    spp: int
    term_spp: int
    wall_time_s: float
    notes: list[str] = field(default_factory=list)

    @property
    def max_abs_delta(self) -> float:
        return float(np.abs(self.delta).max())

    @property
    def noise_floor(self) -> float:
        return float(self.delta_se.max())

    def resolved(self, factor: float = 2.0) -> bool:
        """Whether the largest change exceeds ``factor`` x the floor (else it is a bound)."""
        return self.max_abs_delta > factor * self.noise_floor

    def bound(self, factor: float = 2.0) -> float:
        """An upper bound of the largest true change: |delta| + factor x its SE, maximised."""
        return float((np.abs(self.delta) + factor * self.delta_se).max())


def _mtf_on(image: np.ndarray, pitch: float, grid: np.ndarray) -> np.ndarray:
    """The exact MTF of ``image`` on ``grid`` (lp/mm)."""
    return mtf_on_grid(image, pitch, grid, api="airr.render.stray").mtf


def _band(pitch: float, image: np.ndarray, f_max: float) -> np.ndarray:
    """The band grid up to ``f_max`` (:func:`airr.mtf.band_frequencies`) of ``image``'s exact MTF."""
    f = mtf_on_grid(image, pitch, api="airr.render.stray").frequencies
    return band_frequencies(f, f_max, api="airr.render.stray")


def _setup(scene: SceneConfig, margin_mm: float):
    """The scene without and with stray paths, the pitch, the direct view and Eq. 8's region."""
    plain, stray = scene.replace(stray_paths=False), scene.replace(stray_paths=True)
    src = render_source(plain).numpy()
    return plain, stray, scene.pixel_pitch_mm, src, bright_mask(src, scene.pixel_pitch_mm, margin_mm)


def _check(api: str, seeds, spp: int, term_spp: int, min_seeds: int) -> tuple[int, ...]:
    seeds = tuple(int(s) for s in seeds)
    if len(seeds) < min_seeds:
        raise ValueError(f"{api}: seeds={seeds!r}: at least {min_seeds} are needed for a noise floor.")
    for name, v in (("spp", spp), ("term_spp", term_spp)):
        if isinstance(v, bool) or int(v) != v or v < 1:
            raise ValueError(f"{api}: {name}={v!r} must be an integer >= 1.")
    return seeds


def surface_reflection_effect(
    scene: SceneConfig,
    a: float,
    c_mm: float,
    mu: float,
    *,
    seeds=(0, 1, 2, 3),
    spp: int = 256,
    term_spp: int = 512,
    f_max: float = 1.0,
    margin_mm: float = DEFAULT_MARGIN_MM,
) -> StrayEffect:
    """MTF effect of the sheet's surface reflection (G), by common random numbers.

    Args:
        scene: the scene (its ``stray_paths`` is ignored: I is rendered without, G with).
        a, c_mm, mu: the sheet's parameters (G is rendered at mu = 0, see the module).
        seeds: at least 2 seeds; seed k renders I with seed k and G with
            k + :data:`GHOST_SEED_OFFSET`.
        spp: samples per pixel of I; term_spp: of G.
        f_max: the band (lp/mm).
        margin_mm: bright region of the luminance ratio (:func:`airr.render.bright_mask`).

    Returns:
        :class:`StrayEffect` (term ``surface reflection``); delta = MTF(I + G) - MTF(I).
    """
    api = "airr.render.stray.surface_reflection_effect()"
    seeds = _check(api, seeds, spp, term_spp, 2)
    t0 = time.perf_counter()
    plain, stray, pitch, src, mask = _setup(scene, margin_mm)
    deltas, d_means, lums, grid = [], [], [], None
    for seed in seeds:
        img = render_midair(plain, a, c_mm, mu, spp=spp, seed=seed).numpy().astype(np.float64)
        ghost = render_midair(stray, a, c_mm, 0.0, spp=term_spp, seed=seed + GHOST_SEED_OFFSET).numpy()
        both = img + ghost
        if grid is None:
            grid = _band(pitch, img, f_max)
        m0 = _mtf_on(img, pitch, grid)
        m1 = _mtf_on(both, pitch, grid)
        deltas.append(m1 - m0)
        d_means.append(mean_mtf(grid, m1, grid[-1]) - mean_mtf(grid, m0, grid[-1]))
        lums.append(luminance_ratio(both, src, mask) / luminance_ratio(img, src, mask) - 1.0)
    return _effect("surface reflection", grid, deltas, d_means, lums, seeds, spp, term_spp, t0)


def stray_path_effect(
    scene: SceneConfig,
    a: float,
    c_mm: float,
    mu: float,
    *,
    seeds=(0, 1, 2, 3),
    spp: int = 1024,
    term_spp: int = 1024,
    f_max: float = 1.0,
    margin_mm: float = DEFAULT_MARGIN_MM,
) -> StrayEffect:
    """MTF effect of all stray paths (G + B): the stray render against the image-forming one.

    Both are averaged over the seeds (images, not MTFs: a noisy image's MTF is biased high),
    the change is taken between the two means, and its standard error from the two halves
    of the seeds (an even number of at least 2): SE = |Delta_1 - Delta_2| / 2 per frequency.
    That SE is itself a noisy (two-sample) estimate; quote it as such.

    Args:
        seeds: an even number of seeds (>= 2); the stray renders use seed +
            :data:`GHOST_SEED_OFFSET`.
        spp: spp of each image-forming render; term_spp: of each stray render.
        Others: as :func:`surface_reflection_effect`.
    """
    api = "airr.render.stray.stray_path_effect()"
    seeds = _check(api, seeds, spp, term_spp, 2)
    if len(seeds) % 2:
        raise ValueError(f"{api}: seeds={seeds!r}: an even number is needed (two halves).")
    t0 = time.perf_counter()
    plain, stray, pitch, src, mask = _setup(scene, margin_mm)
    imgs = [render_midair(plain, a, c_mm, mu, spp=spp, seed=s).numpy().astype(np.float64) for s in seeds]
    strays = [render_midair(stray, a, c_mm, mu, spp=term_spp, seed=s + GHOST_SEED_OFFSET).numpy().astype(np.float64)
              for s in seeds]
    h = len(seeds) // 2
    grid = _band(pitch, imgs[0], f_max)
    parts = []
    for sel in (slice(0, h), slice(h, None), slice(None)):
        i_mean, s_mean = np.mean(imgs[sel], axis=0), np.mean(strays[sel], axis=0)
        m0 = _mtf_on(i_mean, pitch, grid)
        m1 = _mtf_on(s_mean, pitch, grid)
        lum = luminance_ratio(s_mean, src, mask) / luminance_ratio(i_mean, src, mask) - 1.0
        parts.append((m1 - m0, mean_mtf(grid, m1, grid[-1]) - mean_mtf(grid, m0, grid[-1]), lum))
    (d1, dm1, l1), (d2, dm2, l2), (d, dm, lum) = parts
    return StrayEffect(
        term="stray paths", frequencies=grid, delta=d, delta_se=np.abs(d1 - d2) / 2.0, d_mean=dm,
        d_mean_se=abs(dm1 - dm2) / 2.0, luminance_change=lum, luminance_change_se=abs(l1 - l2) / 2.0,
        seeds=seeds, spp=int(spp), term_spp=int(term_spp), wall_time_s=time.perf_counter() - t0,
        notes=["standard errors from two halves (a two-sample estimate)"],
    )


def _effect(term, grid, deltas, d_means, lums, seeds, spp, term_spp, t0) -> StrayEffect:
    d = np.asarray(deltas)
    se = standard_error(d, axis=0)
    return StrayEffect(
        term=term, frequencies=grid, delta=d.mean(axis=0), delta_se=se, d_mean=float(np.mean(d_means)),
        d_mean_se=standard_error(d_means), luminance_change=float(np.mean(lums)),
        luminance_change_se=standard_error(lums), seeds=tuple(seeds), spp=int(spp),
        term_spp=int(term_spp), wall_time_s=time.perf_counter() - t0,
    )
