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

import warnings
from typing import Any

import numpy as np
import torch

from airr.fit.problem import FitProblem, _key
from airr.mtf import mtf_on_grid

__all__ = ["has_mc_noise", "render", "render_variance", "rendered_curve", "surface_ghost_image", "update_corrections"]


def render(
    problem: FitProblem,
    angle: float,
    distance: float,
    a: Any,
    c_mm: Any,
    mu: Any,
    spp: int | None = None,
    seed: int | None = None,
) -> torch.Tensor:
    """The mid-air image of the capture at (angle, distance) by its model (``problem.models``);
    ``spp`` replaces a rendered model's samples (the control variate's reference renders),
    ``seed`` the scene's seed (the Monte Carlo variance of :func:`render_variance`).

    A render with nothing attached (no parameter requires grad, or grad mode off) is kept in
    ``problem.renders`` (:data:`RENDER_MEMO_SIZE` of them) and returned again for the same
    capture, spp, seed and float32 parameters (the renderer's inputs: the same values give
    the same image bit for bit). A render that carries gradients is always made anew.
    """
    attached = torch.is_grad_enabled() and any(isinstance(v, torch.Tensor) and v.requires_grad for v in (a, c_mm, mu))
    key = None
    if not attached:
        setting = problem.setting_for(angle, distance)
        spp_k = int(spp) if spp is not None else int(problem.scene.spp if setting is None else setting.spp)
        seed_k = int(problem.scene.seed if seed is None else seed)
        key = (_key(angle), _key(distance), _f32(a), _f32(c_mm), _f32(mu), spp_k, seed_k)
        hit = problem.renders.get(key)
        if hit is not None:
            problem.renders.move_to_end(key)
            return hit.clone()
    img = _render(problem, angle, distance, a, c_mm, mu, spp, seed)
    if key is not None:
        problem.renders[key] = img.detach().clone()
        while len(problem.renders) > RENDER_MEMO_SIZE:
            problem.renders.popitem(last=False)
    return img


#: Detached renders a problem keeps (:func:`render`): 64^2 float32 images are 16 kB each.
RENDER_MEMO_SIZE = 256


def _f32(v: Any) -> float:
    """The float32 value the renderer receives for a scalar parameter (a float or a tensor)."""
    if isinstance(v, torch.Tensor):
        return float(v.detach().reshape(()).to(torch.float32))
    return float(np.float32(float(v)))


def _render(
    problem: FitProblem, angle: float, distance: float, a: Any, c_mm: Any, mu: Any, spp: int | None, seed: int | None
) -> torch.Tensor:
    setting = problem.setting_for(angle, distance)
    if setting is None:
        from airr.render.api import render_midair

        return render_midair(problem.scene_for(angle, distance), a, c_mm, mu, spp=spp, seed=seed)
    from airr.model import render as model_render

    if spp is not None and setting.kind == "rendered":
        setting = setting.replace(spp=int(spp))
    return model_render(setting, problem.scene_for(angle, distance), a, c_mm, mu, seed=seed)


#: Samples per pixel of the surface ghost added to the fit's curves: the ghost is a broad veil
#: (about 1.6 % of the light at 0 deg), rendered once per capture scene and cached.
GHOST_SPP = 256
_GHOSTS: dict[tuple, torch.Tensor] = {}


def surface_ghost_image(problem: FitProblem, angle: float, distance: float) -> torch.Tensor | None:
    """The sheet's surface-reflection ghost at (angle, distance), or None where it is not added.

    Captures hold the ghost (``scene.surface_reflection``, the default, as airr-synth renders
    them; a camera sees it too), while the image-forming render and the reduced model do not
    trace the surface term. Left out of the fit's curves, the veil lifts the low-frequency MTF
    of the captures against the model's, and the fit answers with a and c_mm biased low
    (measured: a -4 % at c a/(pi R) = 1.2). It does not depend on (a, c_mm, mu) (the stray
    render at mu = 0, :func:`airr.render.stray.surface_ghost`), so it is a constant of the
    fit: rendered once per scene at :data:`GHOST_SPP` and cached, with the captures' display
    (the ghost is that display's reflection, not the fit's enlarged one's). None when the scene has no
    surface term or its model already traces the stray paths.
    """
    scene = problem.scene_for(angle, distance)
    setting = problem.setting_for(angle, distance)
    stray = scene.stray_paths if setting is None else bool(getattr(setting, "stray_paths", scene.stray_paths))
    if not scene.surface_reflection or stray:
        return None
    if problem.captured_display is not None:  # the captures' display, not the fit's enlarged one
        size, texels = problem.captured_display
        scene = scene.replace(display_size_mm=size, source_texture_resolution=texels)
    key = scene.replace(stray_paths=False, spp=GHOST_SPP, seed=0).key()
    if key not in _GHOSTS:
        from airr.render.stray import GHOST_SEED_OFFSET, surface_ghost

        _GHOSTS[key] = torch.from_numpy(surface_ghost(scene, spp=GHOST_SPP, seed=GHOST_SEED_OFFSET))
    return _GHOSTS[key]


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
    a: Any,
    c_mm: Any,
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
    img = render(problem, angle, distance, a, c_mm, problem.mu_render, spp=spp, seed=seed)
    ghost = surface_ghost_image(problem, angle, distance)
    if ghost is not None:
        img = img + ghost.to(img.dtype)
    pitch = problem.scene.pixel_pitch_mm
    if problem.mtf_kind == "surrogate":
        geometry = problem.target(angle, distance).geometry
        curve = mtf_on_grid(img, pitch, problem.frequencies, method="surrogate", geometry=geometry).mtf
    else:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            exact = mtf_on_grid(img, pitch, problem.frequencies, method="exact", oversampling=problem.oversampling)
        curve = torch.from_numpy(exact.mtf)
    corr = problem.corrections.get((_key(angle), _key(distance))) if corrected else None
    return curve if corr is None else curve + corr


def update_corrections(problem: FitProblem, points: list[tuple[float, float]], a: float, c_mm: float) -> None:
    """Control variate for the Monte Carlo error of the fit's renders.

    At the current estimate, renders each (angle, distance) of ``points`` at
    ``reference_spp`` and at the fit's spp (same seed) and stores the difference of their
    MTF curves. The fit's cheap renders plus this (detached) difference estimate the
    reference curve near the estimate: their error is common random numbers' and changes
    slowly with the parameters, while the reference's error is that of many more samples.
    """
    if problem.reference_spp <= 0:
        return
    with torch.no_grad():
        for angle, dist in points:
            if not has_mc_noise(problem, angle, dist):
                continue  # analytic, or already at the reference's spp: nothing to correct
            ref = rendered_curve(problem, angle, dist, a, c_mm, spp=problem.reference_spp, corrected=False)
            low = rendered_curve(problem, angle, dist, a, c_mm, corrected=False)
            delta = (ref - low).detach()
            delta[0] = 0.0
            problem.corrections[(_key(angle), _key(dist))] = delta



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
    if has_mc_noise(problem, angle, distance) and (_key(angle), _key(distance)) in problem.corrections:
        var = var * spp / float(problem.reference_spp)
    return var

