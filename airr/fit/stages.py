"""The paper's three estimation stages (section 3.2) on a :class:`FitProblem`.

1. :func:`fit_joint`: ``a`` and ``c_mm`` jointly at 0 degrees over all floating distances,
   loss Eq. 6 at the shortest distance + ``slope_weight`` x Eq. 7.
2. :func:`fit_angle`: ``a`` per observation angle at the shortest distance (Eq. 6), ``c_mm``
   fixed. At 0 degrees stage 1's ``a`` stands (it was fitted there, with Eq. 6 in its loss).
3. :func:`fit_reflectance`: ``mu`` per observation angle from the luminance ratio (Eq. 8).

``mtf.kind='surrogate'`` (default): gradients flow render -> surrogate MTF -> loss, and the
optimiser (``optim``) steps ``log a`` / ``log c_mm`` (positivity and relative steps; bounds
by projection). ``mtf.kind='exact'``: the exact ISO estimator stays outside the graph, as in
the paper, and :mod:`airr.fit.search` minimises over the stage's one or two log-parameters.
Stage 3 is the same in both: the ratio is linear in mu, so Gauss-Newton steps through the
render's gradient of Eq. 8 converge in two or three renders.

Every render uses the fit scene's fixed ``seed`` (common random numbers): the losses are
smooth deterministic functions of the parameters, and a stage rerun gives the same result.
Measured and rendered images are measured with the same estimator, on the same pixel grid
(captures binned to it) and, for the surrogate, the same edge geometry (the capture's).
"""
from __future__ import annotations

import logging
import math
import time
import warnings
from dataclasses import asdict, dataclass, field
from typing import Any, Callable

import numpy as np
import torch

from airr.fit.data import FitData, FitDataError, Observation
from airr.fit.losses import (
    bin_image,
    SLOPE_UNIT_MM,
    bright_mask,
    fitted_slope,
    frequency_grid,
    luminance_ratio,
    mean_mtf,
    mtf_curve_loss,
    reflectance_loss,
    slope_loss,
)
from airr.scene import SceneConfig, display_margin_mm, edge_blur_mtf, lobe_reach_mm

log = logging.getLogger("airr.fit")

__all__ = [
    "FitProblem",
    "GaussNewton",
    "StageResult",
    "Target",
    "build_problem",
    "fit_angle",
    "fit_joint",
    "fit_reflectance",
    "rendered_curve",
]


# ---------------------------------------------------------------------------------------------
# The problem: measured targets on the fit's grid
# ---------------------------------------------------------------------------------------------


@dataclass
class Target:
    """One capture brought to the fit's grid and measured.

    Attributes:
        floating_distance_mm, observation_angle_deg: where it was taken.
        image: ``(n, n)`` float64 mid-air capture binned to the fit grid.
        mtf: ``(K + 1,)`` its MTF on :attr:`FitProblem.frequencies` (1 at f = 0).
        mean_mtf: its mean MTF over 0 < f <= f_max.
        geometry: the edge geometry fitted on ``image`` (reused for the renders), or None.
        mask: ``(n, n)`` bright-side mask of Eq. 8 (from the binned source), or None.
        ratio: measured luminance ratio, or None without a source view.
        source: ``(n, n)`` binned source view, or None.
    """

    floating_distance_mm: float
    observation_angle_deg: float
    image: np.ndarray
    mtf: np.ndarray
    mean_mtf: float
    geometry: Any = None
    mask: np.ndarray | None = None
    ratio: float | None = None
    source: np.ndarray | None = None


@dataclass
class FitProblem:
    """Everything the stages need: the fit's render scene, frequencies and measured targets."""

    scene: SceneConfig  #: the fit's render scene (0 degrees, shortest distance)
    frequencies: torch.Tensor  #: (K + 1,) float64 lp/mm, 0 .. f_max
    mtf_kind: str  #: 'surrogate' or 'exact'
    oversampling: int
    targets: dict[tuple[float, float], Target]
    distances_mm: list[float]  #: at 0 degrees, increasing
    angles_deg: list[float]  #: 0 first
    mu_render: float = 0.8  #: mu of the MTF stages' renders (the MTF does not depend on it)
    reference_spp: int = 0  #: spp of the control-variate reference renders (0: none)
    noise_realizations: int = 0  #: draws of the camera-noise bias estimate (0: no correction)
    #: Gaussian sigma (mm) the fit adds to the source edge (render.edge_blur_mm): the fit's
    #: renders show the edge blurred by it, the targets' curves carry its MTF
    #: (:func:`airr.scene.edge_blur_mtf`), so both are the same blurred scene's
    edge_blur_mm: float = 0.0
    #: (angle, distance) -> (K + 1,) detached MTF(reference spp) - MTF(fit spp) at the last
    #: corrected point; added to the fit's rendered curves (see :func:`update_corrections`).
    corrections: dict[tuple[float, float], torch.Tensor] = field(default_factory=dict)
    #: (angle, distance) -> the model that images that capture (:mod:`airr.fit.models`);
    #: a capture without an entry is rendered with :attr:`scene` as it is.
    models: dict[tuple[float, float], Any] = field(default_factory=dict)
    model_requested: str = "rendered"  #: the config's model.kind (rendered | analytic | auto)

    @property
    def shortest_mm(self) -> float:
        return self.distances_mm[0]

    def target(self, angle: float, distance: float) -> Target:
        return self.targets[(_key(angle), _key(distance))]

    def scene_for(self, angle: float, distance: float) -> SceneConfig:
        return self.scene.replace(observation_angle_deg=float(angle), floating_distance_mm=float(distance))

    def setting_for(self, angle: float, distance: float) -> Any:
        """The :class:`airr.model.ModelSetting` of the capture at (angle, distance), or None."""
        pm = self.models.get((_key(angle), _key(distance)))
        return None if pm is None else pm.setting

    def measured_means(self) -> torch.Tensor:
        return torch.tensor([self.target(0.0, d).mean_mtf for d in self.distances_mm], dtype=torch.float64)


def _key(x: float) -> float:
    return round(float(x), 6)


#: render.edge_blur_mm when null, with mtf=surrogate (one fit pixel; README "Gradient paths")
DEFAULT_EDGE_BLUR_MM = 0.2


def build_problem(data: FitData, cfg: Any, known_models: Any = None) -> FitProblem:
    """The fit scene and the measured targets from captures and the fit config.

    The fit renders the data's scene, changed where ``scene`` (conf/scene) says, at
    ``render.resolution`` (None: the captures' grid) over the captures' field of view
    (resolution x pitch of the capture), with ``render.seed``, and images every capture with
    the model ``model`` (conf/model) resolves to there (:mod:`airr.fit.models`), at
    ``render.spp``. Captures whose side is a
    multiple of the fit resolution are binned to it; otherwise the fit uses the capture's grid
    divided by its largest divisor that keeps at least that many pixels (or the capture's own
    grid). ``known_models``: ``model=auto``'s picks from a checkpoint
    (:func:`airr.fit.models.model_records`), not chosen again.

    Raises:
        FitDataError: for non-square captures, captures of different fields of view, a
            grid whose Nyquist frequency is below ``mtf.f_max_lpmm``, or a bad ``model``.
    """
    data.check()
    kind = str(cfg.mtf.kind)
    if kind not in ("surrogate", "exact"):
        raise FitDataError(f"airr-fit: mtf.kind={kind!r} is unknown; allowed: 'surrogate', 'exact'.")
    requested = requested_model(cfg)
    obs0 = data.get(0.0, data.distances(0.0)[0])
    shape = obs0.midair.shape
    for o in data.observations:
        if o.midair.shape != shape or (o.source is not None and o.source.shape != shape):
            raise FitDataError(
                f"airr-fit: captures have different shapes ({o.midair.shape} at {o.observation_angle_deg:g} deg, "
                f"{o.floating_distance_mm:g} mm vs {shape}); the fit needs one grid."
            )
        if abs(o.pixel_pitch_mm - obs0.pixel_pitch_mm) > 1e-9:
            raise FitDataError("airr-fit: captures have different pixel pitches; the fit needs one grid.")
    if shape[0] != shape[1]:
        raise FitDataError(f"airr-fit: captures are {shape[0]}x{shape[1]}; the fit renders square images.")
    n_cap = shape[0]
    factor = _bin_factor(n_cap, n_cap if requested.resolution is None else int(requested.resolution))
    n_fit = n_cap // factor
    image_size = n_cap * obs0.pixel_pitch_mm
    pitch = image_size / n_fit
    f_max = float(cfg.mtf.f_max_lpmm)
    if 0.5 / pitch < f_max:
        raise FitDataError(
            f"airr-fit: the fit grid's Nyquist frequency {0.5 / pitch:.3g} lp/mm is below mtf.f_max_lpmm={f_max:g}; "
            "raise render.resolution."
        )
    overrides = scene_changes(cfg)
    blur = cfg.render.edge_blur_mm
    blur = (DEFAULT_EDGE_BLUR_MM if kind == "surrogate" else 0.0) if blur is None else float(blur)
    if not (math.isfinite(blur) and blur >= 0):
        raise FitDataError(f"airr-fit: render.edge_blur_mm={blur!r} must be a finite number >= 0.")
    scene = data.scene.replace(
        # the captures' own source blur (0 for a real display) and the fit's, in quadrature
        edge_blur_mm=math.hypot(float(data.scene.edge_blur_mm), blur),
        image_size_mm=image_size,
        resolution=n_fit,
        spp=int(requested.spp),
        seed=int(cfg.render.seed),
        observation_angle_deg=0.0,
        floating_distance_mm=float(data.distances(0.0)[0]),
    )
    if cfg.render.display_size_mm is not None:
        overrides["display_size_mm"] = float(cfg.render.display_size_mm)
    try:
        scene = scene.replace(**overrides)
    except TypeError as err:
        raise FitDataError(f"airr-fit: scene overrides: {err}.") from None
    scene = _model_terms(scene, requested, data.scene)
    scene = _clear_display_edge(scene, data, cfg)
    try:
        scene.validate()
    except ValueError as err:
        raise FitDataError(str(err)) from None
    freqs = frequency_grid(f_max, int(cfg.mtf.n_frequencies))
    problem = FitProblem(
        scene=scene,
        frequencies=freqs,
        mtf_kind=kind,
        oversampling=int(cfg.mtf.oversampling),
        targets={},
        distances_mm=data.distances(0.0),
        angles_deg=data.angles(),
        mu_render=float(cfg.retroreflector.mu),
        reference_spp=int(cfg.render.reference_spp),
        noise_realizations=int(cfg.mtf.noise_realizations),
        edge_blur_mm=blur,
    )
    needed = [(0.0, d) for d in problem.distances_mm] + [(t, problem.shortest_mm) for t in problem.angles_deg]
    margin = float(cfg.stages.reflectance.margin_mm)
    points = list(dict.fromkeys((_key(t), _key(d)) for t, d in needed))
    for angle, dist in points:
        problem.targets[(angle, dist)] = _make_target(problem, data.get(angle, dist), factor, pitch, margin)
    from airr.fit.models import resolve_point_models

    init = cfg.retroreflector
    try:
        problem.models = resolve_point_models(
            requested, {p: problem.scene_for(*p) for p in points}, n_fit, float(init.a), float(init.c_mm),
            float(init.mu), method=kind, f_max=f_max, known=known_models,
        )
    except ValueError as err:
        raise FitDataError(f"airr-fit: model={requested.kind}: {' '.join(str(err).split())}") from None
    problem.model_requested = requested.kind
    return problem


def requested_model(cfg: Any) -> Any:
    """The config's ``model`` with ``render.spp`` and ``render.resolution``, as a validated
    :class:`airr.model.ModelSetting` (kind may be auto).

    In the fit the samples and the grid are ``render.*`` only (``conf/model`` has no spp or
    resolution: :class:`airr.fit.config.ModelConfig`).

    Raises:
        FitDataError: naming the bad field (:meth:`airr.model.ModelSetting.validate`), or a
            ``model`` that carries ``spp`` / ``resolution``.
    """
    from omegaconf import DictConfig, OmegaConf

    from airr.fit.config import MODEL_FIELDS_SET_BY_RENDER
    from airr.model import setting_from_mapping

    model = cfg.model
    model = dict(OmegaConf.to_container(model, resolve=True) if isinstance(model, DictConfig) else model)
    for key, where in MODEL_FIELDS_SET_BY_RENDER.items():
        if key in model:
            raise FitDataError(f"airr-fit: model.{key}={model[key]!r} is not the model group's in the fit: {where}.")
    model.update(spp=cfg.render.spp, resolution=cfg.render.resolution)
    try:
        return setting_from_mapping(model)
    except ValueError as err:
        msg = " ".join(str(err).split())
        for key in MODEL_FIELDS_SET_BY_RENDER:  # the value came from render.<key>: say so
            if msg.startswith(f"airr.model.ModelSetting: {key}="):
                raise FitDataError(f"airr-fit: render.{msg[len('airr.model.ModelSetting: '):]}") from None
        raise FitDataError(f"airr-fit: model: {msg}") from None


def scene_changes(cfg: Any) -> dict[str, Any]:
    """The ``scene`` group's changes to the dataset's scene: its fields that are not None."""
    return {k: v for k, v in dict(cfg.scene or {}).items() if v is not None}


def _model_terms(scene: SceneConfig, requested: Any, data_scene: SceneConfig) -> SceneConfig:
    """The fit scene with the model's K and terms (what its renders use; auto: the widest K).

    The dataset's scene may carry such switches (how airr-synth made the captures); the fit
    images with its ``model``, and says so where they differ.
    """
    from airr.fit.models import clearance_k_lobes

    terms = asdict(requested.model_terms())
    terms["k_lobes"] = clearance_k_lobes(requested)
    if requested.kind == "auto":  # each capture's pick sets its own terms; K only clears the display
        terms = {"k_lobes": terms["k_lobes"]}
    differ = [f"{n}={getattr(data_scene, n)!r}" for n, v in terms.items() if n != "k_lobes" and getattr(data_scene, n) != v]
    if differ and requested.kind != "auto":
        log.info("the dataset's scene has %s; the fit images with model.* (%s)", ", ".join(differ), requested.name())
    return scene.replace(**terms)


def _bin_factor(n_cap: int, n_want: int) -> int:
    if n_want <= 0:
        raise FitDataError(f"airr-fit: render.resolution={n_want!r} must be a positive integer.")
    best = 1
    for k in range(1, n_cap + 1):
        if n_cap % k == 0 and n_cap // k >= n_want:
            best = k
    return best


def _clear_display_edge(scene: SceneConfig, data: FitData, cfg: Any) -> SceneConfig:
    """Enlarges the fit's display so the lobe never reaches its edge within the bounds on a.

    Keeps the source texel size (texture resolution scaled with the display) so the edge's
    ramp is the captures' one. Gradients near a display edge are biased (DisplayEdgeWarning).
    """
    a_min = min(float(cfg.stages.joint.a_bounds[0]), float(cfg.stages.per_angle.a_bounds[0]))
    c_max = float(cfg.stages.joint.c_bounds_mm[1])
    worst, worst_excess = None, -math.inf
    for o in data.observations:
        sc = scene.replace(observation_angle_deg=o.observation_angle_deg, floating_distance_mm=o.floating_distance_mm)
        excess = lobe_reach_mm(sc, a_min, c_max) - display_margin_mm(sc)
        if excess > worst_excess:
            worst, worst_excess = sc, excess
    if worst_excess < 0:
        return scene
    far, reach, margin = worst, lobe_reach_mm(worst, a_min, c_max), display_margin_mm(worst)
    half_view = 0.5 * far.display_size_mm - margin
    size = 2.0 * (reach + half_view) * 1.05
    texels = int(math.ceil(scene.source_texture_resolution * size / scene.display_size_mm))
    log.info("fit scene: display enlarged to %.0f mm (%d texels) to clear the lobe at a=%g", size, texels, a_min)
    return scene.replace(display_size_mm=size, source_texture_resolution=texels)


def _make_target(problem: FitProblem, o: Observation, factor: int, pitch: float, margin_mm: float) -> Target:
    from airr.mtf import slanted_edge_mtf

    img = bin_image(o.midair, factor)
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            res = slanted_edge_mtf(img, pitch, oversampling=problem.oversampling)
    except ValueError as err:
        raise FitDataError(
            f"airr-fit: the mid-air capture at {o.observation_angle_deg:g} deg, {o.floating_distance_mm:g} mm has no "
            f"usable slanted edge ({' '.join(str(err).split())})"
        ) from None
    if problem.mtf_kind == "surrogate":
        curve = _surrogate_curve(torch.from_numpy(img), pitch, problem.frequencies, res.geometry).numpy()
        geometry = res.geometry
    else:
        curve = _interp_curve(res, problem.frequencies)
        geometry = None
    if problem.noise_realizations > 0:
        curve = _remove_noise_bias(img, curve, pitch, problem.frequencies, res.geometry, problem.noise_realizations)
    curve = curve * blur_mtf(problem, o.observation_angle_deg)
    t = Target(
        floating_distance_mm=o.floating_distance_mm,
        observation_angle_deg=o.observation_angle_deg,
        image=img,
        mtf=curve,
        mean_mtf=float(mean_mtf(problem.frequencies, torch.from_numpy(curve))),
        geometry=geometry,
    )
    if o.source is not None:
        src = bin_image(o.source, factor)
        t.source = src
        t.mask = bright_mask(src, pitch, margin_mm)
        t.ratio = luminance_ratio(img, src, t.mask)
    return t


def blur_mtf(problem: FitProblem, angle: float) -> np.ndarray:
    """``(K + 1,)`` MTF of the fit's source blur at ``angle`` (ones without blur)."""
    return edge_blur_mtf(problem.frequencies.numpy(), problem.edge_blur_mm, angle)


def camera_noise_variance(img: np.ndarray, pitch: float, margin_mm: float = 2.0) -> np.ndarray:
    """Per-pixel variance of a capture's camera noise, ``alpha I + beta`` (shot + read noise).

    Measured on the two plateaus (pixels ``margin_mm`` from the edge on either side) from
    differences of vertical neighbours, which cancel the near-vertical edge's horizontal
    gradients (and of horizontal neighbours for a near-horizontal edge); the line through
    the two (level, variance) points gives alpha, beta (both clamped at 0). The renders'
    Monte Carlo noise is small on the plateaus.
    """
    bright = bright_mask(img, pitch, margin_mm)
    dark = bright_mask(img.max() + img.min() - img, pitch, margin_mm)
    gy, gx = np.abs(np.diff(img, axis=0)).mean(), np.abs(np.diff(img, axis=1)).mean()
    axis = 0 if gy < gx else 1
    diff = np.diff(img, axis=axis)
    pts = []
    for m in (dark, bright):
        both = m[1:, :] & m[:-1, :] if axis == 0 else m[:, 1:] & m[:, :-1]
        if both.sum() < 8:
            return np.zeros_like(img)
        pts.append((float(img[m].mean()), 0.5 * float(np.var(diff[both]))))
    (i0, v0), (i1, v1) = pts
    alpha = max((v1 - v0) / (i1 - i0), 0.0) if i1 > i0 else 0.0
    beta = max(v0 - alpha * i0, 0.0)
    return alpha * np.clip(img, 0.0, None) + beta


def _remove_noise_bias(
    img: np.ndarray, curve: np.ndarray, pitch: float, freqs: torch.Tensor, geometry: Any, realizations: int
) -> np.ndarray:
    """The capture's MTF without the camera noise's bias: sqrt(MTF^2 - E|noise term|^2).

    Noise adds power to the DFT of the LSF, so a noisy capture's MTF is biased high where
    the MTF is small. The bias is estimated by adding ``realizations`` draws of the
    capture's own noise (:func:`camera_noise_variance`, fixed seed) and measuring how much
    the mean squared MTF grows. The fit's renders have the control variate's (much smaller)
    Monte Carlo noise, so without this the capture looks sharper than any render.
    """
    var = camera_noise_variance(img, pitch)
    if not np.any(var > 0):
        return curve
    rng = np.random.default_rng(0)
    sd = np.sqrt(var)
    noisy = torch.from_numpy(img[None] + sd[None] * rng.standard_normal((realizations, *img.shape)))
    base = _surrogate_curve(torch.from_numpy(img), pitch, freqs, geometry).numpy()
    m = _surrogate_curve(noisy, pitch, freqs, [geometry]).numpy()
    bias = np.maximum((m * m).mean(axis=0) - base * base, 0.0)
    bias[0] = 0.0
    return np.sqrt(np.maximum(curve * curve - bias, 0.0))


def _surrogate_curve(img: torch.Tensor, pitch: float, freqs: torch.Tensor, geometry: Any) -> torch.Tensor:
    from airr.mtf import surrogate_mtf

    return surrogate_mtf(img.to(torch.float64), pitch, frequencies=freqs, geometry=geometry).mtf


def _interp_curve(res: Any, freqs: torch.Tensor) -> np.ndarray:
    f = np.asarray(freqs, dtype=np.float64)
    return np.interp(f, np.asarray(res.frequencies, dtype=np.float64), np.asarray(res.mtf, dtype=np.float64))


# ---------------------------------------------------------------------------------------------
# Rendered curves
# ---------------------------------------------------------------------------------------------


def _render(
    problem: FitProblem, angle: float, distance: float, a: Any, c_mm: Any, mu: Any, spp: int | None = None
) -> torch.Tensor:
    """The mid-air image of the capture at (angle, distance) by its model (``problem.models``);
    ``spp`` replaces a rendered model's samples (the control variate's reference renders)."""
    setting = problem.setting_for(angle, distance)
    if setting is None:
        from airr.render.api import render_midair

        return render_midair(problem.scene_for(angle, distance), a, c_mm, mu, spp=spp)
    from airr.model import render

    if spp is not None and setting.kind == "rendered":
        setting = setting.replace(spp=int(spp))
    return render(setting, problem.scene_for(angle, distance), a, c_mm, mu)


def _has_mc_noise(problem: FitProblem, angle: float, distance: float) -> bool:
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
) -> torch.Tensor:
    """``(K + 1,)`` MTF of the fit's render at (angle, distance), on the problem's frequencies.

    Surrogate: differentiable in ``a`` and ``c_mm`` (tensors), through the capture's edge
    geometry. Exact: the ISO estimator on the detached render (its own edge fit), interpolated.
    With ``corrected`` the control-variate correction of (angle, distance), if any, is added.
    """
    img = _render(problem, angle, distance, a, c_mm, problem.mu_render, spp=spp)
    pitch = problem.scene.pixel_pitch_mm
    if problem.mtf_kind == "surrogate":
        curve = _surrogate_curve(img, pitch, problem.frequencies, problem.target(angle, distance).geometry)
    else:
        from airr.mtf import slanted_edge_mtf

        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            res = slanted_edge_mtf(img.detach().numpy().astype(np.float64), pitch, oversampling=problem.oversampling)
        curve = torch.from_numpy(_interp_curve(res, problem.frequencies))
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
            if not _has_mc_noise(problem, angle, dist):
                continue  # analytic, or already at the reference's spp: nothing to correct
            ref = rendered_curve(problem, angle, dist, a, c_mm, spp=problem.reference_spp, corrected=False)
            low = rendered_curve(problem, angle, dist, a, c_mm, corrected=False)
            delta = (ref - low).detach()
            delta[0] = 0.0
            problem.corrections[(_key(angle), _key(dist))] = delta


# ---------------------------------------------------------------------------------------------
# Stage results
# ---------------------------------------------------------------------------------------------


@dataclass
class StageResult:
    """What one stage (or one angle of a stage) found.

    Attributes:
        params: fitted values (``a``, ``c_mm``, ``mu`` as the stage fits them).
        loss: final loss; ``components``: its terms (``eq6``, ``eq7``, ``eq8``).
        history: loss per iteration or evaluation.
        evaluations: renders-with-loss evaluated; ``seconds``: wall time of the stage.
    """

    params: dict[str, float]
    loss: float
    components: dict[str, float] = field(default_factory=dict)
    history: list[float] = field(default_factory=list)
    evaluations: int = 0
    seconds: float = 0.0
    method: str = ""

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> "StageResult":
        return cls(**d)


Progress = Callable[[int, float], None]


class GaussNewton(torch.optim.Optimizer):
    """Gauss-Newton-preconditioned gradient steps for the stages' small least-squares losses.

    The losses are sums of squared residuals r(x) (Eq. 6: the MTF differences; Eq. 7: the
    slope difference) over one or two log-parameters x. Each step takes the loss gradient
    g = 2 J^T r by autograd through render and surrogate MTF (end to end) and moves by
    ``-lr (2 J^T J)^-1 g``, at most ``max_step`` per coordinate. The metric J^T J comes from
    common-random-number forward differences of r (step ``fd_step``) once per round; with
    ``secant`` it follows the iterate by Broyden's rank-one update from every trial step of
    at least ``fd_step / 2`` (the residuals are evaluated there anyway: no extra render), so
    it stays right along the curved a-c valley. It only preconditions, the descent
    direction is the gradient's. ``gradient`` chooses:
    ``"autograd"`` (that reverse-mode gradient), ``"differences"`` (g = 2 J^T r with the
    difference Jacobian, no backward pass) or ``"jvp"`` (Gauss-Newton proper: J by
    forward-mode autograd, :func:`forward_jacobian`, recomputed at every accepted step).
    The stages drive it (:func:`_minimise`); ``step`` is not used on its own.

    Args:
        params: the log-parameter tensor (one).
        lr: step scale (1: the full Gauss-Newton step).
        max_step: largest change of any log-parameter per step.
        fd_step: forward-difference step of the metric (log-parameter).
        xtol: stop when every coordinate moves less than this.
        damping: initial Levenberg-Marquardt damping (relative to diag J^T J).
        secant: Broyden updates of the metric between difference Jacobians (not with "jvp").
    """

    def __init__(
        self,
        params: Any,
        lr: float = 1.0,
        max_step: float = 0.3,
        fd_step: float = 0.02,
        xtol: float = 1e-3,
        damping: float = 1e-3,
        gradient: str = "autograd",
        secant: bool = True,
    ):
        if gradient not in ("autograd", "jvp", "differences"):
            raise ValueError(
                f"airr.fit.GaussNewton: gradient={gradient!r}; allowed: 'jvp', 'autograd', 'differences'."
            )
        super().__init__(
            params,
            dict(
                lr=lr, max_step=max_step, fd_step=fd_step, xtol=xtol, damping=damping, gradient=gradient,
                secant=bool(secant),
            ),
        )

    def step(self, closure: Any = None) -> Any:  # pragma: no cover - driven by _minimise
        raise RuntimeError("airr.fit.GaussNewton: driven by the fit stages, not by step().")


def _optimizer(cfg: Any, params: list[torch.Tensor], lr: float | None, iterations: int) -> torch.optim.Optimizer:
    from hydra.utils import instantiate

    factory = instantiate(cfg.optim)
    opt = factory(params) if lr is None else factory(params, lr=float(lr))
    if isinstance(opt, torch.optim.LBFGS):
        for g in opt.param_groups:
            g["max_iter"] = int(iterations)
            g["max_eval"] = int(iterations * 5 // 4) + 1
    return opt


def _schedule(lr: float, it: int, total: int) -> float:
    """Cosine decay from ``lr`` to ``lr / 20`` (settles a first-order iterate on the smooth CRN loss)."""
    frac = it / max(total - 1, 1)
    return lr * (0.05 + 0.95 * 0.5 * (1.0 + math.cos(math.pi * frac)))


def _bounds_log(bounds: Any, name: str) -> tuple[float, float]:
    lo, hi = float(bounds[0]), float(bounds[1])
    if not (0 < lo < hi):
        raise FitDataError(f"airr-fit: {name}={[lo, hi]!r} must be two increasing positive numbers.")
    return math.log(lo), math.log(hi)


ResidualFn = Callable[[torch.Tensor], torch.Tensor]


def _minimise(
    problem: FitProblem,
    cfg: Any,
    residual_fn: ResidualFn,
    x0: np.ndarray,
    lo: np.ndarray,
    hi: np.ndarray,
    iterations: int,
    lr: float | None,
    history: list[float],
    progress: Progress | None,
) -> np.ndarray:
    """One optimisation round over log-parameters ``x`` within ``[lo, hi]``.

    Surrogate: the ``optim`` optimiser on ``x`` with gradients of ``loss_fn`` through the
    render (LBFGS: one ``step`` of up to ``iterations`` iterations with its line search;
    others: ``iterations`` steps, cosine-decayed learning rate), projected on the bounds.
    Exact: Nelder-Mead (2-D) or Brent (1-D) on the detached loss (:mod:`airr.fit.search`).
    The loss is ``sum(residual_fn(x)^2)``.
    """
    lo_t, hi_t = torch.from_numpy(lo), torch.from_numpy(hi)

    def loss_fn(x: torch.Tensor) -> torch.Tensor:
        r = residual_fn(x)
        return (r * r).sum()

    def record(loss: float) -> None:
        history.append(loss)
        if progress:
            progress(len(history), loss)

    if problem.mtf_kind == "exact":
        from airr.fit.search import bounded_scalar, nelder_mead

        def f(x: np.ndarray) -> float:
            with torch.no_grad():
                loss = float(loss_fn(torch.as_tensor(np.atleast_1d(x), dtype=torch.float64)))
            record(loss)
            return loss

        if x0.size == 1:
            return np.array([bounded_scalar(lambda t: f(np.array([t])), float(x0[0]), (lo[0], hi[0]), cfg.mtf.search)])
        return nelder_mead(f, x0, (lo, hi), cfg.mtf.search)[0]

    theta = torch.from_numpy(np.clip(x0, lo, hi)).clone().requires_grad_(True)
    opt = _optimizer(cfg, [theta], lr, iterations)
    if isinstance(opt, GaussNewton):
        return _gauss_newton(opt, theta, residual_fn, lo, hi, iterations, record)
    if isinstance(opt, torch.optim.LBFGS):

        def closure() -> torch.Tensor:
            opt.zero_grad()
            loss = loss_fn(torch.maximum(torch.minimum(theta, hi_t), lo_t))
            loss.backward()
            record(float(loss))
            return loss

        opt.step(closure)
    else:
        base = [g["lr"] for g in opt.param_groups]
        for it in range(int(iterations)):
            for g, lr0 in zip(opt.param_groups, base):
                g["lr"] = _schedule(lr0, it, int(iterations))
            opt.zero_grad()
            loss = loss_fn(theta)
            loss.backward()
            opt.step()
            with torch.no_grad():
                theta.copy_(torch.maximum(torch.minimum(theta, hi_t), lo_t))
            record(float(loss))
    with torch.no_grad():
        return torch.maximum(torch.minimum(theta, hi_t), lo_t).numpy().copy()


def forward_jacobian(residual_fn: ResidualFn, x: np.ndarray) -> torch.Tensor:
    """``(M, n)`` Jacobian of ``residual_fn`` at ``x`` by forward-mode autograd, end to end.

    One forward-mode pass per parameter (a dual number through render, Dr.Jit's forward
    derivative and the surrogate MTF). The input also requires grad: ``dr.wrap`` only
    attaches Dr.Jit's AD to torch inputs that do.
    """
    import torch.autograd.forward_ad as fa

    cols = []
    with torch.enable_grad(), fa.dual_level():
        for i in range(x.size):
            tangent = torch.zeros(x.size, dtype=torch.float64)
            tangent[i] = 1.0
            primal = torch.from_numpy(x.copy()).requires_grad_(True)
            r = residual_fn(fa.make_dual(primal, tangent))
            cols.append(fa.unpack_dual(r).tangent.detach().double())
    return torch.stack(cols, dim=1)


def broyden_update(jac: torch.Tensor, dx: np.ndarray, dr: torch.Tensor) -> torch.Tensor:
    """Broyden's rank-one update of ``jac`` ``(M, n)``: the least change with ``J dx = dr``."""
    d = torch.from_numpy(np.asarray(dx, dtype=np.float64))
    return jac + torch.outer(dr - jac @ d, d) / float(d @ d)


def _gauss_newton(
    opt: GaussNewton,
    theta: torch.Tensor,
    residual_fn: ResidualFn,
    lo: np.ndarray,
    hi: np.ndarray,
    iterations: int,
    record: Callable[[float], None],
) -> np.ndarray:
    """Levenberg-Marquardt on the gradient (module docstring of :class:`GaussNewton`)."""
    hp = opt.param_groups[0]
    x = theta.detach().numpy().copy()
    mode = str(hp["gradient"])
    fd_step = float(hp["fd_step"])

    def jacobian(x: np.ndarray) -> torch.Tensor:
        if mode == "jvp":
            return forward_jacobian(residual_fn, x)
        with torch.no_grad():
            r0 = residual_fn(torch.from_numpy(x)).double()
            cols = []
            for i in range(x.size):
                h = fd_step if x[i] + fd_step <= hi[i] else -fd_step
                xh = x.copy()
                xh[i] += h
                cols.append((residual_fn(torch.from_numpy(xh)).double() - r0) / h)
        return torch.stack(cols, dim=1)  # (M, n)

    def evaluate(x: np.ndarray, jac: torch.Tensor) -> tuple[float, torch.Tensor, torch.Tensor]:
        if mode == "autograd":
            t = torch.from_numpy(x).clone().requires_grad_(True)
            r = residual_fn(t)
            loss = (r * r).sum()
            (g,) = torch.autograd.grad(loss, t)
        else:
            with torch.no_grad():
                r = residual_fn(torch.from_numpy(x)).double()
            loss = (r * r).sum()
            g = 2.0 * jac.T @ r
        loss = float(loss.detach())
        record(loss)
        return loss, g.double(), r.detach().double()

    jac = jacobian(x)
    loss, g, r = evaluate(x, jac)
    damping = float(hp["damping"])
    secant = bool(hp.get("secant", False)) and mode != "jvp"
    min_secant = 0.5 * fd_step
    for _ in range(int(iterations) - 1):
        # Levenberg-Marquardt: (J^T J + damping diag) dx = -g / 2, trust-limited.
        jtj = jac.T @ jac
        diag = torch.diag(torch.diag(jtj)) + 1e-15 * torch.eye(x.size, dtype=torch.float64)
        step = -float(hp["lr"]) * torch.linalg.solve(2.0 * (jtj + damping * diag), g).numpy()
        step = np.clip(step, -float(hp["max_step"]), float(hp["max_step"]))
        new = np.clip(x + step, lo, hi)
        moved = float(np.abs(new - x).max())
        if moved < float(hp["xtol"]):
            break
        new_loss, new_g, new_r = evaluate(new, jac)
        if secant and moved >= min_secant:
            # A secant over at least half the difference step: the Monte Carlo roughness of
            # the CRN residuals (a ~3 % scale in a) stays out of the metric.
            jac = broyden_update(jac, new - x, new_r - r)
        if new_loss < loss:
            x, loss, g, r = new, new_loss, new_g, new_r
            damping = max(damping / 3.0, 1e-6)
            if mode == "jvp":
                # Gauss-Newton proper: the exact Jacobian at every accepted point
                jac = jacobian(x)
                g = 2.0 * jac.T @ new_r
        else:
            damping *= 10.0
        if secant and mode == "differences":
            g = 2.0 * jac.T @ r  # the updated metric's model gradient at the current point
    return x


def _rounds(
    problem: FitProblem,
    cfg: Any,
    loss_fn: ResidualFn,
    x0: np.ndarray,
    lo: np.ndarray,
    hi: np.ndarray,
    st: Any,
    points: list[tuple[float, float]],
    to_params: Callable[[np.ndarray], tuple[float, float]],
    progress: Progress | None,
) -> tuple[np.ndarray, list[float]]:
    """A first round, then ``render.correction_rounds`` rounds each after a new correction."""
    history: list[float] = []
    x = _minimise(problem, cfg, loss_fn, x0, lo, hi, int(st.iterations), st.lr, history, progress)
    # The rounds also restart the optimiser (a new metric at the estimate), so they run for
    # captures without Monte Carlo noise too (the analytic model: no correction to make).
    extra = int(cfg.render.correction_rounds) if problem.reference_spp > 0 else 0
    for _ in range(extra):
        update_corrections(problem, points, *to_params(x))
        x = _minimise(problem, cfg, loss_fn, x, lo, hi, int(st.iterations), st.lr, history, progress)
    return x, history


# ---------------------------------------------------------------------------------------------
# Stage 1
# ---------------------------------------------------------------------------------------------


def joint_residuals(
    problem: FitProblem, a: Any, c_mm: Any, slope_weight: float, all_distances: bool = False
) -> torch.Tensor:
    """Residuals whose squares sum to Eq. 6 (shortest distance) + ``slope_weight`` x Eq. 7.

    With ``all_distances``, Eq. 6 is the mean over every floating distance instead (an
    option beyond the paper: more data for the weakly identified c_mm).

    Returns:
        ``(K + 1,)`` (or ``(N K + 1,)``): ``(y_i - t_i) / sqrt(K)`` for the K frequencies
        above 0, then ``sqrt(slope_weight) (d_cg - d_real)`` (slopes per 100 mm).
    """
    curves = [rendered_curve(problem, 0.0, d, a, c_mm) for d in problem.distances_mm]
    target0 = torch.from_numpy(problem.target(0.0, problem.shortest_mm).mtf)
    k = target0.numel() - 1
    if all_distances:
        n = len(curves)
        r6 = torch.cat(
            [(cu[1:] - torch.from_numpy(problem.target(0.0, d).mtf)[1:]) / math.sqrt(k * n)
             for cu, d in zip(curves, problem.distances_mm)]
        )
    else:
        r6 = (curves[0][1:] - target0[1:]) / math.sqrt(k)
    means = torch.stack([mean_mtf(problem.frequencies, cu) for cu in curves])
    dist = torch.tensor(problem.distances_mm, dtype=torch.float64)
    d_cg = fitted_slope(dist, means) * SLOPE_UNIT_MM
    d_real = fitted_slope(dist, problem.measured_means()) * SLOPE_UNIT_MM
    r7 = math.sqrt(slope_weight) * (d_cg - d_real)
    return torch.cat([r6, r7.reshape(1)])


def joint_loss(
    problem: FitProblem, a: Any, c_mm: Any, slope_weight: float, all_distances: bool = False
) -> tuple[torch.Tensor, dict[str, float]]:
    """Eq. 6 at the shortest distance + ``slope_weight`` x Eq. 7 over all distances (0 deg)."""
    r = joint_residuals(problem, a, c_mm, slope_weight, all_distances)
    eq6 = (r[:-1] ** 2).sum()
    eq7 = r[-1] ** 2 / slope_weight if slope_weight > 0 else r[-1] * 0
    return eq6 + slope_weight * eq7, {"eq6": float(eq6), "eq7": float(eq7)}


def fit_joint(problem: FitProblem, cfg: Any, a0: float, c0: float, progress: Progress | None = None) -> StageResult:
    """Stage 1: (a, c_mm) at 0 degrees. See the module docstring."""
    st = cfg.stages.joint
    t0 = time.perf_counter()
    lo_a, hi_a = _bounds_log(st.a_bounds, "stages.joint.a_bounds")
    lo_c, hi_c = _bounds_log(st.c_bounds_mm, "stages.joint.c_bounds_mm")
    lam = float(st.slope_weight)

    every = bool(st.eq6_all_distances)

    def loss_fn(x: torch.Tensor) -> torch.Tensor:
        return joint_residuals(problem, x[0].exp().float(), x[1].exp().float(), lam, every)

    x, history = _rounds(
        problem,
        cfg,
        loss_fn,
        np.array([math.log(a0), math.log(c0)]),
        np.array([lo_a, lo_c]),
        np.array([hi_a, hi_c]),
        st,
        [(0.0, d) for d in problem.distances_mm],
        lambda x: (math.exp(x[0]), math.exp(x[1])),
        progress,
    )
    a, c = math.exp(x[0]), math.exp(x[1])
    with torch.no_grad():
        loss, comp = joint_loss(problem, a, c, lam, every)
    return StageResult(
        params={"a": a, "c_mm": c},
        loss=float(loss),
        components=comp,
        history=history,
        evaluations=len(history) + 1,
        seconds=time.perf_counter() - t0,
        method="search" if problem.mtf_kind == "exact" else "gradient",
    )


# ---------------------------------------------------------------------------------------------
# Stage 2
# ---------------------------------------------------------------------------------------------


def angle_residuals(problem: FitProblem, angle: float, a: Any, c_mm: float) -> torch.Tensor:
    """``(K,)`` residuals ``(y_i - t_i) / sqrt(K)`` of Eq. 6 at ``angle``, shortest distance."""
    curve = rendered_curve(problem, angle, problem.shortest_mm, a, c_mm)
    target = torch.from_numpy(problem.target(angle, problem.shortest_mm).mtf)
    return (curve[1:] - target[1:]) / math.sqrt(target.numel() - 1)


def angle_loss(problem: FitProblem, angle: float, a: Any, c_mm: float) -> torch.Tensor:
    """Eq. 6 at ``angle`` and the shortest floating distance."""
    curve = rendered_curve(problem, angle, problem.shortest_mm, a, c_mm)
    target = torch.from_numpy(problem.target(angle, problem.shortest_mm).mtf)
    return mtf_curve_loss(curve[1:], target[1:])


def fit_angle(
    problem: FitProblem, cfg: Any, angle: float, a0: float, c_mm: float, progress: Progress | None = None
) -> StageResult:
    """Stage 2 at one angle: a by Eq. 6 with c_mm fixed."""
    st = cfg.stages.per_angle
    t0 = time.perf_counter()
    lo, hi = _bounds_log(st.a_bounds, "stages.per_angle.a_bounds")

    def loss_fn(x: torch.Tensor) -> torch.Tensor:
        return angle_residuals(problem, angle, x[0].exp().float(), c_mm)

    # Coarse scan first: oblique MTF curves have notches, so Eq. 6 can have side minima
    # that a local step from the previous angle's a would fall into.
    n, step = int(st.scan_points), float(st.scan_step)
    if n > 1:
        grid = [min(max(math.log(a0) + step * (k - (n - 1) / 2), lo), hi) for k in range(n)]
        with torch.no_grad():
            scan = [float((loss_fn(torch.tensor([x], dtype=torch.float64)) ** 2).sum()) for x in grid]
        a0 = math.exp(grid[int(np.argmin(scan))])

    x, history = _rounds(
        problem,
        cfg,
        loss_fn,
        np.array([math.log(a0)]),
        np.array([lo]),
        np.array([hi]),
        st,
        [(angle, problem.shortest_mm)],
        lambda x: (math.exp(x[0]), c_mm),
        progress,
    )
    a = math.exp(x[0])
    with torch.no_grad():
        loss = float(angle_loss(problem, angle, a, c_mm))
    return StageResult(
        params={"a": a},
        loss=loss,
        components={"eq6": loss},
        history=history,
        evaluations=len(history) + 1,
        seconds=time.perf_counter() - t0,
        method="search" if problem.mtf_kind == "exact" else "gradient",
    )


# ---------------------------------------------------------------------------------------------
# Stage 3
# ---------------------------------------------------------------------------------------------


def rendered_ratio(problem: FitProblem, angle: float, a: Any, c_mm: Any, mu: Any, source_view: torch.Tensor) -> torch.Tensor:
    """Luminance ratio of the fit's render over the capture's bright-side mask (Eq. 8).

    With ``scene.surface_reflection`` (the default; captures hold the sheet's surface
    ghost) and no stray paths in the render, the ghost's own ratio is added: a constant of
    (a, c_mm, mu), 1.6 % of the ratio at 0 deg and L = 50 mm (airr.render.stray).
    """
    target = problem.target(angle, problem.shortest_mm)
    img = _render(problem, angle, problem.shortest_mm, a, c_mm, mu)
    mask = torch.from_numpy(target.mask)
    ratio = luminance_ratio(img.to(torch.float64), source_view, mask)
    scene = problem.scene_for(angle, problem.shortest_mm)
    setting = problem.setting_for(angle, problem.shortest_mm)
    stray = scene.stray_paths if setting is None else bool(getattr(setting, "stray_paths", scene.stray_paths))
    if scene.surface_reflection and not stray:
        from airr.render.stray import surface_ghost_ratio

        ratio = ratio + surface_ghost_ratio(scene, source_view, target.mask)
    return ratio


def source_view(problem: FitProblem, angle: float, spp: int) -> torch.Tensor:
    """The fit's render of the direct source view at ``angle`` (denominator of Eq. 8)."""
    from airr.render.api import render_source

    return render_source(problem.scene_for(angle, problem.shortest_mm), spp=int(spp)).to(torch.float64)


def fit_reflectance(
    problem: FitProblem,
    cfg: Any,
    angle: float,
    a: float,
    c_mm: float,
    mu0: float,
    progress: Progress | None = None,
) -> StageResult:
    """Stage 3 at one angle: mu by Eq. 8.

    Gauss-Newton on the residual r_cg(mu) - r_real: each step renders with mu attached,
    takes d r_cg / d mu by autograd and moves mu by -residual / derivative (clamped to
    [1e-4, 1]); r_cg is linear in mu, so this converges to ``tol`` in two or three renders.
    """
    st = cfg.stages.reflectance
    t0 = time.perf_counter()
    target = problem.target(angle, problem.shortest_mm)
    if target.ratio is None:
        raise FitDataError(f"airr-fit: no source capture at {angle:g} deg for Eq. 8.")
    src = source_view(problem, angle, int(cfg.render.source_spp))
    mu = min(max(float(mu0), 1e-4), 1.0)
    history: list[float] = []
    for it in range(int(st.max_iterations)):
        mu_t = torch.tensor(mu, dtype=torch.float32, requires_grad=True)
        r = rendered_ratio(problem, angle, a, c_mm, mu_t, src)
        loss = reflectance_loss(r, target.ratio)
        (drdmu,) = torch.autograd.grad(r, mu_t)
        history.append(float(loss))
        if progress:
            progress(it + 1, float(loss))
        d = float(drdmu)
        if not (math.isfinite(d) and d > 0):
            raise FitDataError(f"airr-fit: the luminance ratio does not grow with mu at {angle:g} deg (d r/d mu = {d!r}).")
        step = (float(r) - target.ratio) / d
        new = min(max(mu - step, 1e-4), 1.0)
        done = abs(new - mu) < float(st.tol)
        mu = new
        if done:
            break
    with torch.no_grad():
        r = rendered_ratio(problem, angle, a, c_mm, mu, src)
    loss = float(reflectance_loss(r, target.ratio))
    return StageResult(
        params={"mu": mu},
        loss=loss,
        components={"eq8": loss, "ratio_measured": float(target.ratio), "ratio_rendered": float(r)},
        history=history,
        evaluations=len(history) + 1,
        seconds=time.perf_counter() - t0,
        method="gauss-newton",
    )
