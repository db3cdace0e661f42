"""The fit's problem: the captures brought to the fit's grid and measured, with their noise.

:func:`build_problem` turns :class:`airr.fit.data.FitData` and a typed
:class:`airr.fit.config.FitConfig` into a :class:`FitProblem`: the fit's render scene, the
frequency grid and one :class:`Target` per capture the stages use (its MTF on that grid, the
noise's bias removed (and the noise's power, :func:`noise_power`), its mean MTF, edge geometry, luminance ratio, and the covariance
of its MTF from the capture's own noise, :func:`capture_mtf_covariance`).

Measured and rendered images are measured with the same estimator, on the same pixel grid
(captures binned to it) and, for the surrogate, the same edge geometry (the capture's).
"""
from __future__ import annotations

import dataclasses
import logging
import math
import warnings
from collections import OrderedDict
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import torch

from airr._stats import standard_error
from airr.fit.data import FitData, FitDataError, Observation
from airr.fit.losses import bin_image, bright_mask, frequency_grid, luminance_ratio
from airr.mtf import mean_mtf, mtf_on_grid
from airr.scene import SceneConfig, display_margin_mm, edge_blur_mtf, lobe_reach_mm

log = logging.getLogger("airr.fit")

__all__ = [
    "DEFAULT_EDGE_BLUR_MM",
    "FitProblem",
    "PITCH_RTOL",
    "Target",
    "blur_mtf",
    "build_problem",
    "camera_noise_variance",
    "capture_mtf_covariance",
    "capture_noise_variance",
    "noise_power",
    "pool_targets",
    "pooled_covariance",
    "refresh_render_geometry",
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
    #: how many captures were pooled into this target (:func:`pool_targets`)
    n_captures: int = 1
    #: ``(K + 1,)`` the capture's MTF as measured, noise bias included (``mtf`` has it removed)
    mtf_raw: np.ndarray | None = None
    #: ``(K + 1,)`` the power its own noise adds to the squared MTF (:func:`noise_power`): the
    #: likelihood compares ``mtf_raw`` with ``sqrt(model^2 + noise_power)``, which needs no
    #: clipping where the MTF is below the noise; None without a correction
    noise_power: np.ndarray | None = None
    #: the display image each capture shows at its field (one per pooled capture), where the
    #: dataset gives them: the fit renders each capture with its own and averages the curves
    source_images: tuple[str, ...] | None = None
    #: the edge geometry of each :attr:`source_images` render (the surrogate's)
    geometries: list[Any] | None = None
    #: (a, c_mm) of the render whose own edge geometry the surrogate measures this point's
    #: renders along (:func:`refresh_render_geometry`), or None: the capture's geometry
    render_geometry_at: tuple[float, float] | None = None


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
    #: (angle, distance) -> ``(K + 1, K + 1)`` covariance of the control variate's reference curve
    #: from its own render noise and the ghost's error (:func:`airr.fit.rendering.reference_covariance`)
    reference_cov: dict[tuple[float, float], np.ndarray] = field(default_factory=dict)
    #: (display_size_mm, source_texture_resolution) of the captures' own scene, before the fit
    #: enlarges its display: the surface ghost is the captures' display seen in the sheet
    captured_display: tuple[float, int] | None = None
    #: sentences on how the captures were used (left-out captures, pooling); in the result's notes
    notes: list[str] = field(default_factory=list)
    #: the scene the fit assumes for the captures (:func:`scene_assumptions`; results.json)
    assumptions: dict[str, Any] = field(default_factory=dict)
    #: detached fit renders by (capture, float32 a, c_mm, mu, spp, seed), most recent last
    #: (:func:`airr.fit.rendering.render`): the stages and the intervals ask for the same
    #: image several times (a correction's fit-spp render is the render variance's first
    #: curve and the next round's first residuals; a stage's last loss is the curvature's
    #: centre and the plots' curve), and a render is the fit's unit of cost
    renders: "OrderedDict[tuple, torch.Tensor]" = field(default_factory=OrderedDict, repr=False)

    @property
    def shortest_mm(self) -> float:
        return self.distances_mm[0]

    def shortest_at(self, angle: float) -> float:
        """The shortest floating distance with captures at ``angle`` (mm): where stages 2 and
        3 fit it (:meth:`airr.fit.data.FitData.shortest_at`)."""
        ds = [d for (t, d) in self.targets if t == _key(angle)]
        return min(ds) if ds else self.shortest_mm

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


def key_text(x: float) -> str:
    """A point's angle or distance as a checkpoint writes it: :func:`_key`'s value in full, so
    that reading it back gives the same key (``.6g`` wrote 123.4567 mm as "123.457")."""
    return f"{_key(x):.15g}"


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
    pitches = np.array([o.pixel_pitch_mm for o in data.observations], dtype=np.float64)
    pitch_cap = float(np.median(pitches))
    spread = float(np.max(np.abs(pitches / pitch_cap - 1.0)))
    if spread > PITCH_RTOL:
        raise FitDataError(
            f"airr-fit: capture pixel pitches {pitches.min():.6g}..{pitches.max():.6g} mm differ by "
            f"{100 * spread:.3g} % from their median; allowed: {100 * PITCH_RTOL:g} % (one fit grid)."
        )
    if shape[0] != shape[1]:
        raise FitDataError(f"airr-fit: captures are {shape[0]}x{shape[1]}; the fit renders square images.")
    n_cap = shape[0]
    factor = _bin_factor(n_cap, n_cap if requested.resolution is None else int(requested.resolution))
    n_fit = n_cap // factor
    image_size = n_cap * pitch_cap  # the median capture's field; each capture is measured at its own pitch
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
    captured_display = (float(scene.display_size_mm), int(scene.source_texture_resolution))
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
        captured_display=captured_display,
    )
    needed = [(0.0, d) for d in problem.distances_mm] + [(t, data.shortest_at(t)) for t in problem.angles_deg]
    margin = float(cfg.stages.reflectance.margin_mm)
    points = list(dict.fromkeys((_key(t), _key(d)) for t, d in needed))
    init = cfg.retroreflector
    for angle, dist in points:
        caps, refused = [], []
        for o in data.get_all(angle, dist):
            try:
                caps.append(_make_target(problem, o, factor, pitch * (o.pixel_pitch_mm / pitch_cap), margin))
            except FitDataError as err:
                refused.append(str(err))
        if not caps:
            raise FitDataError(refused[0])
        for msg in refused:  # a pooled point keeps its other captures; say which one it lost and why
            why = msg[len("airr-fit: "):] if msg.startswith("airr-fit: ") else msg
            problem.notes.append(f"1 of {len(caps) + len(refused)} captures at {angle:g} deg, {dist:g} mm left out: {why}")
            log.warning("%s", problem.notes[-1])
        problem.targets[(angle, dist)] = caps[0] if len(caps) == 1 else pool_targets(caps)
    from airr.fit.models import resolve_point_models

    try:
        problem.models = resolve_point_models(
            requested, {p: problem.scene_for(*p) for p in points}, n_fit, float(init.a), float(init.c_mm),
            float(init.mu), method=kind, f_max=f_max, known=known_models,
        )
    except ValueError as err:
        raise FitDataError(f"airr-fit: model={requested.kind}: {' '.join(str(err).split())}") from None
    problem.model_requested = requested.kind
    problem.assumptions = scene_assumptions(problem, data, pitches)
    problem.notes.insert(0, problem.assumptions["statement"])
    if any(t.source_images is not None for t in problem.targets.values()):
        problem.notes.append("each capture is rendered with its own source_image (the display as it shows at "
                             "that capture's field, from the dataset) and a point's curves are averaged over them")
        log.info("%s", problem.notes[-1])
    if problem.mtf_kind == "surrogate":
        for angle, dist in points:
            _match_render_geometry(problem, angle, dist, float(init.a), float(init.c_mm))
    return problem


def scene_assumptions(problem: FitProblem, data: FitData, pitches: np.ndarray) -> dict[str, Any]:
    """What the fit takes the captures' scene to be, with a sentence saying it.

    ``d_rr``, the camera distance and the lengths come from the dataset's scene (its
    ``manifest.yaml``: for airr-ingest's datasets, ``captures.yaml``'s ``scene``, defaults
    where it gives none) changed by the fit's ``scene`` group; floating distances are the
    dataset's ``floating_distance_mm``, taken as millimetres. The path lengths
    ``R = (d_rr + L) / cos(angle)`` follow from them, so a and a_per_mm depend on them.
    Captures per point count those used (after any left out).
    """
    sc = problem.scene
    d_rr = float(sc.retroreflector_distance_mm)
    ds = problem.distances_mm
    per_angle = {f"{t:g}": float(data.shortest_at(t)) for t in problem.angles_deg}
    r_range = [d_rr + ds[0], d_rr + ds[-1]]
    counts = {f"{t:g} deg, {d:g} mm": int(tg.n_captures) for (t, d), tg in problem.targets.items()}
    pooled = any(n > 1 for n in counts.values())
    desc = _dataset_description(data)
    statement = (
        f"scene assumed: floating distances L = {', '.join(f'{d:g}' for d in ds)} mm at 0 deg (the dataset's "
        f"floating_distance_mm read as mm), d_rr = {d_rr:g} mm (sheet to beam splitter), so R = d_rr + L = "
        f"{r_range[0]:g}..{r_range[1]:g} mm at 0 deg; camera distance {float(sc.camera_distance_mm):g} mm; "
        f"capture pixel pitch {float(np.min(pitches)):.5g}..{float(np.max(pitches)):.5g} mm at the image plane "
        f"(the dataset's, median {float(np.median(pitches)):.5g}), fit grid {sc.resolution} px of "
        f"{sc.pixel_pitch_mm:.4g} mm over {sc.image_size_mm:.4g} mm; oblique angles fitted at "
        + ", ".join(f"{k} deg: {v:g} mm" for k, v in per_angle.items() if k != "0")
        + ("" if len(per_angle) > 1 else "none")
        + (f"; captures per point {counts}, pooled as their mean curve (covariance: in every direction the "
           "larger of their own noise and their spread, over N)" if pooled else "")
    )
    log.info("%s", statement)
    return {
        "statement": statement,
        "floating_distance_unit": "mm (the dataset's floating_distance_mm as given)",
        "floating_distances_mm": [float(d) for d in ds],
        "retroreflector_distance_mm": d_rr,
        "path_length_mm_at_0deg": r_range,
        "camera_distance_mm": float(sc.camera_distance_mm),
        "capture_pixel_pitch_mm": {"min": float(np.min(pitches)), "median": float(np.median(pitches)),
                                   "max": float(np.max(pitches))},
        "fit_pixel_pitch_mm": float(sc.pixel_pitch_mm),
        "fit_resolution": int(sc.resolution),
        "image_size_mm": float(sc.image_size_mm),
        "stage2_distance_mm": per_angle,
        "captures_per_point": counts,
        "pooling": ("mean curve per (angle, distance); covariance: in every direction the larger of the "
                    "captures' own noise / N and their sample covariance / N (ddof 1)") if pooled
        else "one capture per point",
        "dataset_description": desc,
    }


def _dataset_description(data: FitData) -> str | None:
    """The ``description`` of the dataset's ``manifest.yaml`` (None for an in-memory one)."""
    root = getattr(data.dataset, "root", None)
    if root is None:
        return None
    try:
        import yaml

        with open(f"{root}/manifest.yaml", encoding="utf-8") as fh:
            doc = yaml.safe_load(fh)
    except (OSError, ValueError):
        return None
    desc = doc.get("description") if isinstance(doc, dict) else None
    return str(desc) if desc else None


#: Largest relative difference of a capture's pixel pitch from the captures' median: real
#: photos' magnifications differ by a few percent (camera distance and focus per photo).
PITCH_RTOL = 0.05


def pool_targets(caps: list[Target]) -> Target:
    """One target from several captures at the same (angle, distance): their mean curve, and
    the covariance of that mean from their own noise and their spread.

    Real data have several captures per point: one per accepted edge of a chart photo
    (airr-ingest) and repeated photos. Their curves may differ by more than their noise (edge
    anisotropy, focus and position between photos), so the mean's covariance is
    :func:`pooled_covariance`: in every direction of curve space the larger of the captures'
    own noise (each capture's :attr:`Target.mtf_cov`) and their spread about the mean. The
    spread alone (a sample covariance of N = 3 or 4 curves over 20 frequencies) has rank
    N - 1, so it says nothing about the other directions; weighting by it gave the fit
    arbitrary weights there. :attr:`Target.n_captures` records N.

    Args:
        caps: two or more targets on the same frequency grid.
    """
    n = len(caps)
    curves = np.stack([c.mtf for c in caps])
    mean = curves.mean(axis=0)
    noise = np.stack([np.zeros((mean.size, mean.size)) if c.mtf_cov is None else c.mtf_cov for c in caps])
    cov = pooled_covariance(curves, noise)
    first = caps[0]
    t = Target(
        floating_distance_mm=first.floating_distance_mm,
        observation_angle_deg=first.observation_angle_deg,
        image=first.image,
        mtf=mean,
        mean_mtf=float(np.mean([c.mean_mtf for c in caps])),
        geometry=None,  # the captures' edges differ: the renders get their own (_match_render_geometry)
        mtf_cov=cov,
        n_captures=n,
        source_images=_pooled_sources(caps),
    )
    if all(c.mtf_raw is not None and c.noise_power is not None for c in caps):
        t.mtf_raw = np.stack([c.mtf_raw for c in caps]).mean(axis=0)
        t.noise_power = np.stack([c.noise_power for c in caps]).mean(axis=0)
    if all(c.ratio is not None for c in caps):
        ratios = np.array([float(c.ratio) for c in caps])
        t.source, t.mask = first.source, first.mask
        t.ratio = float(ratios.mean())
        t.ratio_stderr = standard_error(ratios)
    return t


def pooled_covariance(curves: np.ndarray, noise: np.ndarray) -> np.ndarray:
    """``(K + 1, K + 1)`` covariance of the mean of N curves measured with their own noise.

    The mean's noise covariance is ``mean(noise) / N`` (independent captures); their spread
    is ``S = cov(curves, ddof=1) / N``. In the noise's whitened coordinates
    (``L L^T = mean(noise) / N``) every direction gets the larger of the two: with
    ``L^-1 S L^-T = V diag(l) V^T`` the result is ``L V diag(max(l, 1)) V^T L^T``. Where the
    captures differ by more than their noise (real photos: edge anisotropy, focus) the spread
    rules in the directions it spans; elsewhere (all but N - 1 directions) the noise does.
    With no measured noise (all zeros) it is ``S``. Entry 0 (f = 0, where every MTF is 1)
    is zero.

    Args:
        curves: ``(N, K + 1)`` the captures' curves, N >= 2.
        noise: ``(N, K + 1, K + 1)`` each curve's covariance from its own noise.
    """
    curves = np.asarray(curves, dtype=np.float64)
    n = curves.shape[0]
    spread = np.cov(curves[:, 1:], rowvar=False, ddof=1).reshape(curves.shape[1] - 1, -1) / n
    floor = np.asarray(noise, dtype=np.float64).mean(axis=0)[1:, 1:] / n
    d = np.diag(floor)
    if np.all(d > 0):
        chol = np.linalg.cholesky(0.5 * (floor + floor.T) + 1e-12 * float(d.mean()) * np.eye(d.size))
        inv = np.linalg.inv(chol)
        lam, vec = np.linalg.eigh(inv @ spread @ inv.T)
        half = chol @ vec
        body = (half * np.maximum(lam, 1.0)) @ half.T
    else:
        body = spread
    cov = np.zeros((curves.shape[1], curves.shape[1]))
    cov[1:, 1:] = 0.5 * (body + body.T)
    return cov


def _pooled_sources(caps: list[Target]) -> tuple[str, ...] | None:
    """The pooled captures' own source images in order, or None when none has one.

    Raises:
        FitDataError: some captures of the point have one and others do not (the model
            curve is the mean over the captures' renders, so each needs its pattern).
    """
    have = [c.source_images is not None for c in caps]
    if not any(have):
        return None
    if not all(have):
        raise FitDataError(
            f"airr-fit: the captures at {caps[0].observation_angle_deg:g} deg, {caps[0].floating_distance_mm:g} mm: "
            f"{sum(have)} of {len(caps)} have a source_image; give one to every capture of a point or to none."
        )
    return tuple(s for c in caps for s in c.source_images)


def _match_render_geometry(problem: FitProblem, angle: float, dist: float, a: float, c_mm: float) -> None:
    """The surrogate measures the fit's renders along an edge geometry: the capture's where the
    capture shows the fit scene's edge (airr-synth's data), else the render's own.

    A real capture's edge (its angle, place and polarity in the crop) is not the fit scene's
    source edge; measuring a render along the capture's edge line would be wrong. The
    render's geometry is fitted on one render at the initial (a, c_mm) (detached), and again
    at the estimate with every correction (:func:`refresh_render_geometry`). It replaces the
    capture's when the point pools several captures or the two edge lines differ by more
    than half a pixel at either end of the crop. A single capture whose source view shows its
    edge line is kept as it is, without the render.
    """
    from airr.mtf import slanted_edge_mtf

    t = problem.target(angle, dist)
    if t.source_images is not None:  # each capture's own pattern: each render's own edge
        _fit_render_geometry(problem, angle, dist, a, c_mm)
        return
    if t.geometry is not None and t.n_captures == 1 and t.source is not None:
        # a capture with its source view (airr-synth's data): the same camera saw the fit
        # scene's edge if the source view's edge line is the capture's; no render needed
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            try:
                src = slanted_edge_mtf(t.source, problem.scene.pixel_pitch_mm, oversampling=problem.oversampling).geometry
            except ValueError:
                src = None
        if src is not None and _same_edge(t.geometry, src):
            return
    own = _render_geometry(problem, angle, dist, a, c_mm)
    if t.geometry is None or not _same_edge(t.geometry, own):
        t.geometry = own
        t.render_geometry_at = (float(a), float(c_mm))


def refresh_render_geometry(problem: FitProblem, points: list[tuple[float, float]], a: float, c_mm: float) -> None:
    """Fits the render's own edge geometry again at (a, c_mm), where a point uses one.

    The estimator's edge fit on a render depends a little on the render's blur, so a geometry
    fitted at the initial (a, c_mm) and kept measured the renders differently from how the
    captures, at the true blur, were measured: on the JPEG chain at a = 1600 /rad, c = 0.35 mm
    the fit started at 1000 /rad, 0.4 mm ended 0.4 % higher in a than one started at the truth,
    and the whole difference went away with the geometry fitted at the truth. The stages call
    this with every control-variate correction, at the current estimate.
    """
    for angle, dist in points:
        if problem.target(angle, dist).render_geometry_at is not None:  # set by _match_render_geometry only
            _fit_render_geometry(problem, angle, dist, a, c_mm)


def _fit_render_geometry(problem: FitProblem, angle: float, dist: float, a: float, c_mm: float) -> None:
    """The point's render geometry at (a, c_mm): each own pattern's render's, else the scene's."""
    t = problem.target(angle, dist)
    if t.source_images is not None:
        t.geometries = [_render_geometry(problem, angle, dist, a, c_mm, src) for src in t.source_images]
    else:
        t.geometry = _render_geometry(problem, angle, dist, a, c_mm)
    t.render_geometry_at = (float(a), float(c_mm))


def _render_geometry(
    problem: FitProblem, angle: float, dist: float, a: float, c_mm: float, source_image: str | None = None
) -> Any:
    """The exact estimator's edge geometry of one detached fit render at (a, c_mm)."""
    from airr.fit.rendering import render
    from airr.mtf import slanted_edge_mtf

    with torch.no_grad():
        img = render(problem, angle, dist, a, c_mm, problem.mu_render, source_image=source_image)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return slanted_edge_mtf(img.detach().numpy().astype(np.float64), problem.scene.pixel_pitch_mm,
                                oversampling=problem.oversampling).geometry


def _same_edge(g1: Any, g2: Any) -> bool:
    if g1.shape != g2.shape or g1.transposed != g2.transposed or g1.polarity != g2.polarity:
        return False
    n = g1.shape[1] if g1.transposed else g1.shape[0]
    rows = np.array([0.0, n - 1.0])

    def line(g: Any) -> np.ndarray:
        t = (rows - g.row_center) / g.row_scale
        return sum(c * t**k for k, c in enumerate(g.coefficients))

    return bool(np.all(np.abs(line(g1) - line(g2)) <= 0.5))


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


#: Unless ``render.clearance_a`` says otherwise, the fit's display is cleared for a lobe down
#: to this fraction of the initial a and a ray shift up to :data:`CLEARANCE_C_FACTOR` times
#: the initial c_mm (within the bounds). The bounds themselves are wide (any physical sheet):
#: clearing the display for a = 100 /rad would take a display metres wide.
CLEARANCE_A_FRACTION = 0.4
CLEARANCE_C_FACTOR = 5.0


def clearance_parameters(cfg: Any) -> tuple[float, float]:
    """``(a, c_mm)`` the fit's display is cleared for: the blurriest lobe and the largest shift
    it must hold without reaching the display's edge. An estimate of a below it is flagged in
    the result's notes."""
    a_lo = min(float(cfg.stages.joint.a_bounds[0]), float(cfg.stages.per_angle.a_bounds[0]))
    wanted = cfg.render.clearance_a
    a_min = CLEARANCE_A_FRACTION * float(cfg.retroreflector.a) if wanted is None else float(wanted)
    if not (math.isfinite(a_min) and a_min > 0):
        raise FitDataError(f"airr-fit: render.clearance_a={wanted!r} must be a finite number > 0 (1/rad) or null.")
    c_max = min(float(cfg.stages.joint.c_bounds_mm[1]), CLEARANCE_C_FACTOR * float(cfg.retroreflector.c_mm))
    return max(a_lo, a_min), c_max


def _clear_display_edge(scene: SceneConfig, data: FitData, cfg: Any) -> SceneConfig:
    """Enlarges the fit's display so the lobe never reaches its edge for a and c_mm within
    :func:`clearance_parameters`.

    Keeps the source texel size (texture resolution scaled with the display) so the edge's
    ramp is the captures' one. Gradients near a display edge are biased (DisplayEdgeWarning).
    """
    if any(o.source_image is not None for o in data.observations):
        # the captures' own source images cover the captures' display: an enlarged display
        # would stretch them (they are drawn with a dark surround, so its edge is far dark)
        log.info("fit scene: the captures' own source images keep the captures' %g mm display", scene.display_size_mm)
        return scene
    a_min, c_max = clearance_parameters(cfg)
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
    img = bin_image(o.midair, factor)
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            exact = mtf_on_grid(img, pitch, method="exact", oversampling=problem.oversampling)
    except ValueError as err:
        raise FitDataError(
            f"airr-fit: the mid-air capture at {o.observation_angle_deg:g} deg, {o.floating_distance_mm:g} mm has no "
            f"usable slanted edge ({' '.join(str(err).split())})"
        ) from None
    res = exact.estimate
    if problem.mtf_kind == "surrogate":
        curve = _surrogate_on_grid(img, pitch, problem.frequencies, res.geometry)
        geometry = res.geometry
    else:
        curve = exact.at(problem.frequencies)
        geometry = None
    var = capture_noise_variance(img, pitch, res.geometry)
    g = blur_mtf(problem, o.observation_angle_deg)
    raw, power = curve * g, None
    if problem.noise_realizations > 0:
        own = curve if problem.mtf_kind == "surrogate" else None  # the surrogate's curve: noise_power's base
        power = noise_power(img, pitch, problem.frequencies, res.geometry, problem.noise_realizations, var,
                            base=own) * g * g
        curve = np.sqrt(np.maximum(raw * raw - power, 0.0))
    else:
        curve = raw
    cov = capture_mtf_covariance(img, pitch, problem.frequencies, res.geometry, problem.noise_draws, variance=var)
    t = Target(
        floating_distance_mm=o.floating_distance_mm,
        observation_angle_deg=o.observation_angle_deg,
        image=img,
        mtf=curve,
        mean_mtf=float(mean_mtf(problem.frequencies, torch.from_numpy(curve))),
        geometry=geometry,
        mtf_cov=cov * np.outer(g, g),
        mtf_raw=raw,
        noise_power=power,
        source_images=None if o.source_image is None else (str(o.source_image),),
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
    img: np.ndarray,
    pitch: float,
    freqs: torch.Tensor,
    geometry: Any,
    draws: int,
    seed: int = 1,
    variance: np.ndarray | None = None,
    extra: np.ndarray | None = None,
) -> np.ndarray:
    """``(K + 1, K + 1)`` covariance of a capture's MTF from its own noise.

    The capture's per-pixel noise variance (``variance``, else :func:`capture_noise_variance`:
    the plateaus' shot + read noise, raised near the edge to the pixels' own scatter about
    the edge's ESF); ``draws`` images with that noise added (fixed ``seed``) go through the
    surrogate estimator on the capture's edge geometry, and the sample covariance of their
    MTFs is the covariance of the capture's MTF to first order (the estimator is smooth in
    the pixels at this noise level). ``extra``: ``(draws, H, W)`` further error draws added to
    the images (a render's ghost polynomial, :func:`airr.fit.rendering.reference_covariance`).
    Zeros when ``draws`` is 0 or no noise is measurable.
    """
    k = int(freqs.numel())
    if draws <= 1:
        return np.zeros((k, k))
    var = capture_noise_variance(img, pitch, geometry) if variance is None else variance
    if not np.any(var > 0):
        return np.zeros((k, k))
    rng = np.random.default_rng(seed)
    noisy = img[None] + np.sqrt(var)[None] * rng.standard_normal((int(draws), *img.shape))
    if extra is not None:
        noisy = noisy + extra
    m = _surrogate_on_grid(noisy, pitch, freqs, [geometry])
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


#: Width (px) of the normal-distance bins of :func:`capture_noise_variance`'s scatter profile.
SCATTER_BIN_PX = 1.0


def capture_noise_variance(img: np.ndarray, pitch: float, geometry: Any = None, margin_mm: float = 2.0) -> np.ndarray:
    """Per-pixel variance of a capture's noise: the plateaus' model, raised near the edge.

    The plateaus give shot + read noise (:func:`camera_noise_variance`), but a capture can be
    noisier across its edge than on either side: a render's Monte Carlo noise is largest
    where its lobe straddles the edge (measured at 64 spp: 20-25 times the plateaus'
    variance there), and a camera's demosaicing or compression can add to it there too. So
    each pixel's residual against the edge's own ESF (bins of 1/4 px along the normal,
    linear between their centroids, each residual corrected by ``n / (n - 1)`` for its bin's
    mean) is averaged in bins of :data:`SCATTER_BIN_PX` of normal distance, smoothed
    (1-2-1), and a pixel's variance is the larger of that profile and the plateaus' model.
    The profile includes whatever else scatters about the ESF (a ragged edge, shading
    along it): noise as far as the estimator can tell.

    Args:
        img: ``(H, W)`` the capture (linear).
        pitch: pixel pitch (mm).
        geometry: the capture's :class:`airr.mtf.EdgeGeometry` (None: the plateaus only).
        margin_mm: distance from the edge of the plateaus.

    Returns:
        ``(H, W)`` variance (image units squared).
    """
    flat = camera_noise_variance(img, pitch, margin_mm)
    if geometry is None:
        return flat
    a = np.asarray(img, dtype=np.float64)
    a = a.T if geometry.transposed else a
    d = geometry.normal_distances().ravel()
    v = a.ravel()
    fine = np.floor(d * 4.0).astype(np.int64)
    fine -= fine.min()
    n = np.bincount(fine)
    keep = n > 0
    centre = np.bincount(fine, weights=d)[keep] / n[keep]
    mean = np.bincount(fine, weights=v)[keep] / n[keep]
    if centre.size < 4:
        return flat
    nf = n[fine].astype(np.float64)
    r2 = (v - np.interp(d, centre, mean)) ** 2 * np.where(nf > 1, nf / np.maximum(nf - 1, 1), 0.0)
    coarse = np.floor(d / SCATTER_BIN_PX + 0.5).astype(np.int64)
    coarse -= coarse.min()
    m = np.bincount(coarse, weights=(nf > 1).astype(np.float64))
    prof = np.bincount(coarse, weights=r2) / np.maximum(m, 1.0)
    prof = np.where(m >= 8, prof, 0.0)
    if prof.size >= 3:
        padded = np.pad(prof, 1, mode="edge")
        prof = 0.25 * padded[:-2] + 0.5 * padded[1:-1] + 0.25 * padded[2:]
    scatter = prof[coarse].reshape(a.shape)
    scatter = scatter.T if geometry.transposed else scatter
    return np.maximum(flat, scatter)


def noise_power(
    img: np.ndarray,
    pitch: float,
    freqs: torch.Tensor,
    geometry: Any,
    realizations: int,
    variance: np.ndarray | None = None,
    base: np.ndarray | None = None,
) -> np.ndarray:
    """``(K + 1,)`` power a capture's own noise adds to its squared MTF, ``E|M|^2 - |M_0|^2``.

    Noise adds power to the DFT of the LSF, so a noisy capture's MTF is biased high where
    the MTF is small. The power is estimated by adding ``realizations`` draws of the
    capture's own noise (``variance``, else :func:`capture_noise_variance`; fixed seed) and
    measuring how much the mean squared MTF grows. The fit's renders have the control
    variate's (much smaller) Monte Carlo noise, so a capture compared without it looks
    sharper than any render, and c_mm comes out low. Zeros at f = 0 and without noise.
    ``base`` is the capture's own surrogate curve on ``geometry`` where the caller has it
    (measured again otherwise).
    """
    k = int(freqs.numel())
    var = capture_noise_variance(img, pitch, geometry) if variance is None else variance
    if not np.any(var > 0):
        return np.zeros(k)
    rng = np.random.default_rng(0)
    sd = np.sqrt(var)
    noisy = img[None] + sd[None] * rng.standard_normal((realizations, *img.shape))
    if base is None:
        base = _surrogate_on_grid(img, pitch, freqs, geometry)
    m = _surrogate_on_grid(noisy, pitch, freqs, [geometry])
    power = np.maximum((m * m).mean(axis=0) - base * base, 0.0)
    power[0] = 0.0
    return power


def _surrogate_on_grid(img: np.ndarray, pitch: float, freqs: torch.Tensor, geometry: Any) -> np.ndarray:
    """``(K + 1,)`` (``(B, K + 1)`` for a batch) surrogate MTF of capture pixels, detached to NumPy.

    :func:`airr.mtf.mtf_on_grid` on the capture's edge geometry; the NumPy result is what a
    capture's curve, noise bias and covariance are stored as (no gradient is needed there).
    """
    return mtf_on_grid(torch.from_numpy(img), pitch, freqs, method="surrogate", geometry=geometry).mtf.detach().numpy()

