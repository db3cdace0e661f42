"""The fit's problem: the captures brought to the fit's grid and measured, with their noise.

:func:`build_problem` turns :class:`airr.fit.data.FitData` and a typed
:class:`airr.fit.config.FitConfig` into a :class:`FitProblem`: the fit's render scene, the
frequency grid and one :class:`Target` per capture the stages use (its MTF on that grid, the
camera noise's bias removed, its mean MTF, edge geometry, luminance ratio, and the covariance
of its MTF from the capture's own noise, :func:`capture_mtf_covariance`).

Measured and rendered images are measured with the same estimator, on the same pixel grid
(captures binned to it) and, for the surrogate, the same edge geometry (the capture's).
"""
from __future__ import annotations

import dataclasses
import logging
import math
import warnings
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import torch

from airr.fit.data import FitData, FitDataError, Observation
from airr.fit.losses import bin_image, bright_mask, frequency_grid, luminance_ratio, mean_mtf
from airr.scene import SceneConfig, display_margin_mm, edge_blur_mtf, lobe_reach_mm

log = logging.getLogger("airr.fit")

__all__ = [
    "DEFAULT_EDGE_BLUR_MM",
    "FitProblem",
    "Target",
    "blur_mtf",
    "build_problem",
    "camera_noise_variance",
    "capture_mtf_covariance",
    "requested_model",
    "scene_changes",
]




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
        mtf_cov: ``(K + 1, K + 1)`` covariance of ``mtf`` from the capture's camera noise.
        ratio_stderr: standard error of ``ratio`` (pixel spread of the bright regions).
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
    #: ``(K + 1, K + 1)`` covariance of :attr:`mtf` from the capture's own camera noise
    #: (:func:`capture_mtf_covariance`; zeros where none is measurable)
    mtf_cov: np.ndarray | None = None
    #: standard error of :attr:`ratio` from the pixel spread of both bright regions, or None
    ratio_stderr: float | None = None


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
    noise_draws: int = 0  #: draws of the captures' MTF covariance (0: none; fit.noise_draws)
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
    #: (angle, distance) -> ``(K, K)`` whitener of the curve residual (:mod:`airr.fit.likelihood`)
    whiteners: dict[tuple[float, float], torch.Tensor] = field(default_factory=dict)
    #: (angle, distance) -> ``(K + 1,)`` Monte Carlo variance of the corrected rendered curve
    render_var: dict[tuple[float, float], np.ndarray] = field(default_factory=dict)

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
        noise_draws=int(cfg.fit.noise_draws),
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
    if dataclasses.is_dataclass(model):
        model = dataclasses.asdict(model)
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
    scene = cfg.scene
    if dataclasses.is_dataclass(scene):
        scene = dataclasses.asdict(scene)
    return {k: v for k, v in dict(scene or {}).items() if v is not None}


def _model_terms(scene: SceneConfig, requested: Any, data_scene: SceneConfig) -> SceneConfig:
    """The fit scene with the model's K and terms (what its renders use; auto: the widest K).

    The dataset's scene may carry such switches (how airr-synth made the captures); the fit
    images with its ``model``, and says so where they differ.
    """
    from airr.fit.models import clearance_k_lobes

    terms = dataclasses.asdict(requested.model_terms())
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
    g = blur_mtf(problem, o.observation_angle_deg)
    curve = curve * g
    cov = capture_mtf_covariance(img, pitch, problem.frequencies, res.geometry, problem.noise_draws)
    t = Target(
        floating_distance_mm=o.floating_distance_mm,
        observation_angle_deg=o.observation_angle_deg,
        image=img,
        mtf=curve,
        mean_mtf=float(mean_mtf(problem.frequencies, torch.from_numpy(curve))),
        geometry=geometry,
        mtf_cov=cov * np.outer(g, g),
    )
    if o.source is not None:
        src = bin_image(o.source, factor)
        t.source = src
        t.mask = bright_mask(src, pitch, margin_mm)
        t.ratio = luminance_ratio(img, src, t.mask)
        t.ratio_stderr = ratio_stderr(img, src, t.mask, t.ratio)
    return t


def ratio_stderr(midair: np.ndarray, source: np.ndarray, mask: np.ndarray, ratio: float) -> float:
    """Standard error of the luminance ratio ``mean(midair[mask]) / mean(source[mask])``.

    Each image's mean over the bright mask has the standard error ``std / sqrt(N)`` of its
    pixels there (independent pixel noise; a shading across the region makes this an upper
    bound), propagated to the ratio in relative terms. Works for renders (Monte Carlo noise)
    and captures (camera noise) alike.

    Args:
        midair, source: ``(n, n)`` images on the same grid.
        mask: ``(n, n)`` bool, the bright region of Eq. 8.
        ratio: the ratio of the two means.
    """
    m, s_ = np.asarray(midair, dtype=np.float64)[mask], np.asarray(source, dtype=np.float64)[mask]
    n = max(int(mask.sum()), 2)
    rel2 = (m.std(ddof=1) / m.mean()) ** 2 / n + (s_.std(ddof=1) / s_.mean()) ** 2 / n
    return float(abs(ratio) * math.sqrt(rel2))


def capture_mtf_covariance(
    img: np.ndarray, pitch: float, freqs: torch.Tensor, geometry: Any, draws: int, seed: int = 1
) -> np.ndarray:
    """``(K + 1, K + 1)`` covariance of a capture's MTF from its own camera noise.

    The capture's per-pixel noise variance is measured on its flat regions
    (:func:`camera_noise_variance`, shot + read noise); ``draws`` images with that noise added
    (fixed ``seed``) go through the surrogate estimator on the capture's edge geometry, and
    the sample covariance of their MTFs is the covariance of the capture's MTF to first order
    (the estimator is smooth in the pixels at this noise level). Zeros when ``draws`` is 0 or
    no noise is measurable (a noise-free render): the capture's own Monte Carlo noise near the
    edge, if any, is not seen here, and the fit's chi^2/dof scaling of the intervals carries it.
    """
    k = int(freqs.numel())
    if draws <= 1:
        return np.zeros((k, k))
    var = camera_noise_variance(img, pitch)
    if not np.any(var > 0):
        return np.zeros((k, k))
    rng = np.random.default_rng(seed)
    noisy = torch.from_numpy(img[None] + np.sqrt(var)[None] * rng.standard_normal((int(draws), *img.shape)))
    m = _surrogate_curve(noisy, pitch, freqs, [geometry]).numpy()
    cov = np.cov(m, rowvar=False)
    cov[0, :] = 0.0
    cov[:, 0] = 0.0
    return cov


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

