"""The fit's rendered curves: each capture imaged by its model, measured like the capture, with
the control variate that removes most of the cheap renders' Monte Carlo error, and that
error's own variance.

* :func:`rendered_curve`: the MTF of the fit's render at (angle, distance) on the problem's
  frequencies (surrogate: differentiable in a and c_mm; exact: the ISO estimator, detached),
  plus the control-variate correction of that capture.
* :func:`update_corrections`: the control variate, MTF(reference spp) - MTF(fit spp) at the
  current estimate, common random numbers.
* :func:`render_variance`: the Monte Carlo variance of a corrected curve, from renders at
  other seeds.

Every render uses the fit scene's fixed ``seed`` (common random numbers): the losses are
smooth deterministic functions of the parameters, and a stage rerun gives the same result.
"""
from __future__ import annotations

import logging
import warnings
import cv2
import numpy as np
import torch

from airr._cache import LRUCache
from airr.fit.fitproblem import FitProblem
from airr.fit.noise import capture_mtf_covariance, capture_noise_variance, noise_power
from airr.fit.points import Point, key, point
from airr.model import render as model_render
from airr.mtf import EdgeGeometry, mtf_on_grid, slanted_edge_mtf
from airr.render.api import render_midair
from airr.render.mitsuba_scene import load_source_image
from airr.render.stray import GHOST_POLY_DEGREE, GHOST_SEED_OFFSET, SmoothedGhost, smooth_ghost, surface_ghost

log = logging.getLogger("airr.fit")

#: A parameter of a render: a float, or a scalar tensor (gradients flow where it requires grad).
Scalar = float | torch.Tensor

__all__ = [
    "adds_surface_ghost",
    "has_mc_noise",
    "render",
    "point_seed",
    "reference_covariance",
    "reference_curve",
    "render_variance",
    "rendered_curve",
    "smoothed_ghost",
    "source_texels",
    "surface_ghost_image",
    "update_corrections",
]


def render(
    problem: FitProblem,
    angle: float,
    distance: float,
    a: Scalar,
    c_mm: Scalar,
    mu: Scalar,
    spp: int | None = None,
    seed: int | None = None,
    source_image: str | None = None,
) -> torch.Tensor:
    """The mid-air image of the capture at (angle, distance) by its model (``problem.models``);
    ``spp`` replaces a rendered model's samples (the control variate's reference renders),
    ``seed`` the scene's seed (the Monte Carlo variance of :func:`render_variance`),
    ``source_image`` the scene's source (a capture's own pattern, :attr:`airr.fit.targets.Target.source_images`).

    A render with nothing attached (no parameter requires grad, or grad mode off) is kept in
    the fit's render memo (:attr:`airr.fit.state.FitState.renders`) and returned again for
    the same capture, spp, seed and float32 parameters (the renderer's inputs: the same
    values give the same image bit for bit). A render that carries gradients is always made
    anew.
    """
    attached = torch.is_grad_enabled() and any(isinstance(v, torch.Tensor) and v.requires_grad for v in (a, c_mm, mu))
    key = None
    if not attached:
        setting = problem.setting_for(angle, distance)
        spp_k = int(spp) if spp is not None else int(problem.scene.spp if setting is None else setting.spp)
        seed_k = int(problem.scene.seed if seed is None else seed)
        key = (*point(angle, distance), _f32(a), _f32(c_mm), _f32(mu), spp_k, seed_k, source_image)
        hit = problem.state.renders.get(key)
        if hit is not None:
            return hit
    img = _render(problem, angle, distance, a, c_mm, mu, spp, seed, source_image)
    if key is not None:
        problem.state.renders.put(key, img)
    return img


def _f32(v: Scalar) -> float:
    """The float32 value the renderer receives for a scalar parameter (a float or a tensor)."""
    if isinstance(v, torch.Tensor):
        return float(v.detach().reshape(()).to(torch.float32))
    return float(np.float32(float(v)))


def _render(
    problem: FitProblem, angle: float, distance: float, a: Scalar, c_mm: Scalar, mu: Scalar, spp: int | None, seed: int | None,
    source_image: str | None,
) -> torch.Tensor:
    setting = problem.setting_for(angle, distance)
    scene = problem.scene_for(angle, distance)
    # a capture's own pattern goes in as texels (one compiled scene serves every pattern),
    # blurred by the fit's source blur as the scene's own edge is (the targets carry its MTF)
    source = None if source_image is None else source_texels(source_image, problem.edge_blur_mm, scene.display_size_mm)
    if setting is None:
        return render_midair(scene, a, c_mm, mu, spp=spp, seed=seed, source=source)
    if spp is not None and setting.kind == "rendered":
        setting = setting.replace(spp=int(spp))
    return model_render(setting, scene, a, c_mm, mu, seed=seed, source=source)


#: Source images kept (one per capture pattern and blur; the least recently used goes first).
SOURCE_CACHE_SIZE = 64
_SOURCES: LRUCache[torch.Tensor] = LRUCache(SOURCE_CACHE_SIZE)


def source_texels(path: str, blur_mm: float = 0.0, display_size_mm: float = 1.0) -> torch.Tensor:
    """``(H, W)`` float32 texels of a capture's own source image, Gaussian-blurred by
    ``blur_mm`` (sigma, mm; the image covers ``display_size_mm``); read once, cached."""
    key = (str(path), float(blur_mm), float(display_size_mm))

    def build() -> torch.Tensor:
        tex = load_source_image(key[0])
        if blur_mm > 0:
            texel_mm = display_size_mm / tex.shape[1]
            tex = cv2.GaussianBlur(tex, (0, 0), blur_mm / texel_mm, borderType=cv2.BORDER_REPLICATE)
        return torch.from_numpy(np.ascontiguousarray(tex, dtype=np.float32))

    return _SOURCES.get_or_build(key, build)


#: Samples per pixel of the surface ghost added to the fit's curves: the ghost is a broad,
#: faint veil (docs/benchmarks.md, "Notebooks and the model-term ablation"), rendered once
#: per capture scene, smoothed
#: (:func:`airr.render.stray.smooth_ghost`) and cached.
GHOST_SPP = 256
#: Ghosts kept (one per capture scene and pattern; the least recently used goes first).
GHOST_CACHE_SIZE = 64
_GHOSTS: LRUCache[SmoothedGhost] = LRUCache(GHOST_CACHE_SIZE)


def surface_ghost_image(
    problem: FitProblem, angle: float, distance: float, source_image: str | None = None
) -> torch.Tensor | None:
    """The sheet's surface-reflection ghost at (angle, distance), or None where it is not added.

    Captures hold the ghost (``scene.surface_reflection``, the default, as airr-synth renders
    them; a camera sees it too), while the image-forming render and the reduced model do not
    trace the surface term. Left out of the fit's curves, the veil lifts the low-frequency MTF
    of the captures against the model's, and the fit answers with a and c_mm biased low. It
    does not depend on (a, c_mm, mu) (the stray render at mu = 0,
    :func:`airr.render.stray.surface_ghost`), so it is a constant of the fit: rendered once
    per scene at :data:`GHOST_SPP`, its Monte Carlo noise removed by a smooth polynomial
    (:func:`airr.render.stray.smooth_ghost`; a noisy ghost is a fixed noise pattern in every
    model image) and cached, with the captures' display (the ghost is that display's
    reflection, not the fit's enlarged one's), showing ``source_image`` where a capture gives
    its own pattern. The polynomial keeps an error from the render's noise; each point's ghost
    has its own seed (:func:`point_seed`), so the errors do not add up over the distances, and
    the weights carry it (:func:`reference_covariance`). None when the scene has no surface
    term or its model already traces the stray paths.
    """
    ghost = smoothed_ghost(problem, angle, distance, source_image)
    return None if ghost is None else torch.from_numpy(ghost.image)


def smoothed_ghost(
    problem: FitProblem, angle: float, distance: float, source_image: str | None = None
) -> SmoothedGhost | None:
    """The :class:`airr.render.stray.SmoothedGhost` behind :func:`surface_ghost_image`, or None."""
    if not adds_surface_ghost(problem, angle, distance):
        return None
    scene = problem.scene_for(angle, distance)
    if problem.captured_display is not None:  # the captures' display, not the fit's enlarged one
        size, texels = problem.captured_display
        scene = scene.replace(display_size_mm=size, source_texture_resolution=texels)
    seed = GHOST_SEED_OFFSET + point_seed(problem, angle, distance)
    key = (scene.replace(stray_paths=False, spp=GHOST_SPP, seed=0).key(), source_image, seed)

    def build() -> SmoothedGhost:
        source = None if source_image is None else source_texels(source_image, 0.0, scene.display_size_mm)
        ghost = smooth_ghost(surface_ghost(scene, spp=GHOST_SPP, seed=seed, source=source))
        if not ghost.smoothed:
            log.warning(
                "fit: the surface ghost at %g deg, %g mm has structure a degree-%d polynomial does not follow "
                "(residual %.2fx its render noise); it is added as rendered, with its Monte Carlo noise",
                angle, distance, GHOST_POLY_DEGREE, ghost.excess,
            )
        return ghost

    return _GHOSTS.get_or_build(key, build)


#: Seeds of one point's renders that need not be common to the other points: the control
#: variate's reference and the ghost. Common random numbers across the distances would make
#: their errors alike at every distance, so that they add up in the fit instead of averaging.
POINT_SEED_STRIDE = 7919


def point_seed(problem: FitProblem, angle: float, distance: float) -> int:
    """A seed of its own for the point (angle, distance), from the fit's ``render.seed``."""
    keys = list(problem.targets)
    k = point(angle, distance)
    index = keys.index(k) if k in keys else len(keys)
    return int(problem.scene.seed) * 1_000_003 + POINT_SEED_STRIDE * (index + 1)


def adds_surface_ghost(problem: FitProblem, angle: float, distance: float) -> bool:
    """Whether the fit adds the sheet's surface ghost at (angle, distance): the scene has the
    surface term and the capture's model does not already trace the stray paths."""
    scene = problem.scene_for(angle, distance)
    setting = problem.setting_for(angle, distance)
    stray = scene.stray_paths if setting is None else bool(getattr(setting, "stray_paths", scene.stray_paths))
    return bool(scene.replace(stray_paths=stray).adds_surface_ghost)


def has_mc_noise(problem: FitProblem, angle: float, distance: float) -> bool:
    """Whether the capture's fit render has Monte Carlo noise a reference render would reduce."""
    setting = problem.setting_for(angle, distance)
    if setting is None:  # a problem built without models: the scene's render, always corrected
        return problem.reference_spp > 0
    return setting.kind == "rendered" and setting.spp < problem.reference_spp


def rendered_curve(
    problem: FitProblem,
    angle: float,
    distance: float,
    a: Scalar,
    c_mm: Scalar,
    *,
    spp: int | None = None,
    corrected: bool = True,
    seed: int | None = None,
) -> torch.Tensor:
    """``(K + 1,)`` MTF of the fit's render at (angle, distance), on the problem's frequencies.

    Surrogate: differentiable in ``a`` and ``c_mm`` (tensors), through the capture's edge
    geometry. Exact: the ISO estimator on the detached render (its own edge fit), interpolated.
    With ``corrected`` the control-variate correction of (angle, distance), if any, is added.
    """
    target = problem.target(angle, distance)
    geoms = problem.edge_geometries(angle, distance)
    if target.source_images is None:
        curve = _one_curve(problem, angle, distance, a, c_mm, spp, seed, None, geoms[0])
    else:  # every pooled capture rendered with its own pattern; the mean curve, as the target's
        curves = [_one_curve(problem, angle, distance, a, c_mm, spp, seed, src, g)
                  for src, g in zip(target.source_images, geoms)]
        curve = torch.stack(curves).mean(dim=0)
    corr = problem.state.corrections.get(point(angle, distance)) if corrected else None
    return curve if corr is None else curve + corr


def _one_curve(
    problem: FitProblem, angle: float, distance: float, a: Scalar, c_mm: Scalar, spp: int | None, seed: int | None,
    source_image: str | None, geometry: EdgeGeometry | None,
) -> torch.Tensor:
    """``(K + 1,)`` MTF of one render (with its ghost), measured as :func:`rendered_curve` says."""
    return _measure(problem, _imaged(problem, angle, distance, a, c_mm, spp, seed, source_image), geometry)


def _imaged(
    problem: FitProblem, angle: float, distance: float, a: Scalar, c_mm: Scalar, spp: int | None, seed: int | None,
    source_image: str | None,
) -> torch.Tensor:
    """``(n, n)`` the fit's image of the capture at (angle, distance): its render plus its ghost."""
    img = render(problem, angle, distance, a, c_mm, render_mu(problem, angle), spp=spp, seed=seed,
                 source_image=source_image)
    ghost = surface_ghost_image(problem, angle, distance, source_image)
    return img if ghost is None else img + ghost.to(img.dtype)


def render_mu(problem: FitProblem, angle: float) -> float:
    """The mu the MTF stages render ``angle``'s points at: the captures' own where the fit has
    estimated it (:attr:`airr.fit.state.FitState.render_mu`), else ``problem.mu_render``.

    Without a ghost the MTF does not depend on mu (a gain); with one it does, through the
    ghost's share of the image, which is larger the dimmer the sheet's retro image.
    """
    return problem.state.render_mu.get(key(angle), problem.mu_render)


def _measure(problem: FitProblem, img: torch.Tensor, geometry: EdgeGeometry | None) -> torch.Tensor:
    """``(K + 1,)`` MTF of a fit image on the problem's frequencies (:func:`rendered_curve`)."""
    pitch = problem.scene.pixel_pitch_mm
    if problem.mtf_kind == "surrogate":
        return mtf_on_grid(img, pitch, problem.frequencies, method="surrogate", geometry=geometry).mtf
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        exact = mtf_on_grid(img, pitch, problem.frequencies, method="exact", oversampling=problem.oversampling)
    return torch.from_numpy(exact.mtf)


def update_corrections(problem: FitProblem, points: list[Point], a: float, c_mm: float) -> None:
    """Control variate for the Monte Carlo error of the fit's renders.

    At the current estimate, renders each (angle, distance) of ``points`` at
    ``reference_spp`` and at the fit's spp (same seed) and stores the difference of their
    MTF curves. The fit's cheap renders plus this (detached) difference estimate the
    reference curve near the estimate: their error is common random numbers' and changes
    slowly with the parameters, while the reference's error is that of many more samples.
    The reference curve has its own noise's power removed (:func:`reference_curve`).
    """
    if problem.reference_spp <= 0:
        return
    with torch.no_grad():
        for angle, dist in points:
            if not has_mc_noise(problem, angle, dist):
                continue  # analytic, or already at the reference's spp: nothing to correct
            ref = reference_curve(problem, angle, dist, a, c_mm)
            low = rendered_curve(problem, angle, dist, a, c_mm, corrected=False)
            delta = (ref - low).detach()
            delta[0] = 0.0
            problem.state.set_correction(point(angle, dist), delta)


def reference_curve(problem: FitProblem, angle: float, distance: float, a: float, c_mm: float) -> torch.Tensor:
    """``(K + 1,)`` the control variate's reference curve at (angle, distance): the MTF of the
    ``reference_spp`` render (at the point's own seed, :func:`point_seed`) with the power its
    own Monte Carlo noise adds removed; its covariance goes to the fit's state
    (:attr:`airr.fit.state.FitState.reference_cov`).

    Noise adds power to the squared MTF (:func:`airr.fit.noise.noise_power`), so a reference
    curve taken as measured is sharper than the noise-free image where the MTF is small; the
    captures' curves have their noise's power accounted for. The power is that of the
    render's per-pixel noise, removed in quadrature:
    ``sqrt(max(m^2 - p, 0))``. With ``mtf.noise_realizations = 0`` the curve is as measured.
    """
    target = problem.target(angle, distance)
    sources = (None,) if target.source_images is None else target.source_images
    geoms = problem.edge_geometries(angle, distance)
    seed = int(problem.scene.seed) + point_seed(problem, angle, distance)
    curves, covs = [], []
    for src, geometry in zip(sources, geoms):
        img = _imaged(problem, angle, distance, a, c_mm, problem.reference_spp, seed, src)
        curve = _measure(problem, img, geometry)
        pixels = img.detach().double().numpy()
        pitch = problem.scene.pixel_pitch_mm
        edge = geometry if geometry is not None else _edge_geometry(pixels, pitch, problem.oversampling)
        if edge is not None:
            # the render's per-pixel noise, measured on it as a capture's is (its plateaus and
            # its scatter about its ESF; docs/fitting.md checks it against repeated renders)
            var = capture_noise_variance(pixels, pitch, edge)
            if problem.noise_realizations > 0:
                power = torch.from_numpy(noise_power(pixels, pitch, problem.frequencies, edge,
                                                     problem.noise_realizations, var))
                m = curve.double()
                curve = torch.sqrt(torch.clamp(m * m - power, min=0.0)).to(curve.dtype)
            covs.append(reference_covariance(problem, pixels, edge, var, smoothed_ghost(problem, angle, distance, src)))
        curves.append(curve)
    if len(covs) == len(curves):  # the mean of independent curves
        problem.state.set_reference_cov(point(angle, distance), sum(covs) / len(covs) ** 2)
    return torch.stack(curves).mean(dim=0)


#: Seed of :func:`reference_covariance`'s draws.
REFERENCE_DRAWS_SEED = 3


def reference_covariance(
    problem: FitProblem, pixels: np.ndarray, edge: EdgeGeometry, variance: np.ndarray,
    ghost: SmoothedGhost | None = None,
) -> np.ndarray:
    """``(K + 1, K + 1)`` covariance of a reference curve from its render's own noise and the
    ghost polynomial's error.

    The render's per-pixel Monte Carlo ``variance`` is propagated through the estimator by
    ``fit.noise_draws`` draws, as a capture's is (:func:`airr.fit.noise.capture_mtf_covariance`),
    with, where a ghost is added, draws of the ghost's error
    (:meth:`airr.render.stray.SmoothedGhost.error_draws`). A variance from a few renders at
    other seeds has too few degrees of freedom for its inverse, the weight, to be trusted
    (docs/fitting.md, "The rendered path's bias").
    """
    draws = int(problem.noise_draws)
    extra = None if ghost is None or draws <= 1 else ghost.error_draws(draws, seed=REFERENCE_DRAWS_SEED + 1)
    return capture_mtf_covariance(pixels, problem.scene.pixel_pitch_mm, problem.frequencies, edge, draws,
                                  seed=REFERENCE_DRAWS_SEED, variance=variance, extra=extra)


def _edge_geometry(pixels: np.ndarray, pitch: float, oversampling: int) -> EdgeGeometry | None:
    """The exact estimator's edge geometry of an image, or None where it finds no edge."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        try:
            return slanted_edge_mtf(pixels, pitch, oversampling=oversampling).geometry
        except ValueError:
            return None


#: Seed offset of :func:`render_variance`'s renders (away from the fit's and airr-synth's seeds).
VARIANCE_SEED_OFFSET = 104729


def render_variance(problem: FitProblem, angle: float, distance: float, a: float, c_mm: float, seeds: int) -> np.ndarray:
    """``(K + 1,)`` Monte Carlo variance of the fit's (corrected) curve at (angle, distance).

    The fit's render is repeated at ``seeds`` other seeds (same spp) and the sample variance
    of their MTF curves, with the fit seed's own, is the variance of one fit-spp curve. With a
    control-variate correction the curve's Monte Carlo error is the reference's (the fit
    render's own error cancels near the correction point), so the variance is scaled by
    fit spp / reference spp. Zeros for a model without Monte Carlo noise (analytic) or with
    ``seeds`` < 1.
    """
    k = int(problem.frequencies.numel())
    setting = problem.setting_for(angle, distance)
    noisy = (setting is None) or setting.kind == "rendered"
    if seeds < 1 or not noisy:
        return np.zeros(k)
    with torch.no_grad():
        base = int(problem.scene.seed) + VARIANCE_SEED_OFFSET
        curves = [rendered_curve(problem, angle, distance, a, c_mm, corrected=False).numpy()]
        curves += [
            rendered_curve(problem, angle, distance, a, c_mm, corrected=False, seed=base + 7 * i).numpy()
            for i in range(int(seeds))
        ]
    var = np.var(np.stack(curves), axis=0, ddof=1)
    var[0] = 0.0
    spp = int(problem.scene.spp if setting is None else setting.spp)
    if has_mc_noise(problem, angle, distance) and point(angle, distance) in problem.state.corrections:
        var = var * spp / float(problem.reference_spp)
    return var

