"""Structured configs of the fit (``airr-fit``): dataclasses registered in Hydra's ConfigStore.

The dataclasses are the schema of ``conf/fit.yaml`` and its groups, so a misspelt key or a
value of the wrong type fails at composition with one message naming it. Group files extend
the schema nodes stored here (``defaults: [<name>_schema]``); the optimiser nodes are
``_target_`` configs with ``_partial_: true`` that :func:`hydra.utils.instantiate` turns into
``functools.partial(torch.optim.X, ...)``, called later with the stage's parameters.

Config tree (``conf/``)::

    fit.yaml            primary config: defaults list, run name, render settings, hydra dirs
    data/               where the captures come from (root: a folder with a manifest; null: bundled)
    scene/              default | dataset: changes to the dataset's scene (:class:`SceneOverrides`)
    model/              rendered | analytic | auto: how the fit images the scene
                        (:class:`ModelConfig`: :class:`airr.model.ModelSetting` less spp and
                        resolution, which are render.*; resolved per capture by
                        :mod:`airr.fit.models`)
    retroreflector/     initial values of a, c_mm, mu
    mtf/                surrogate (gradients through the torch estimator) | exact (search)
    optim/              gauss_newton | lbfgs | adam | sgd: the gradient optimiser of stages 1-2
    loss/               paper | likelihood: the loss of stages 1-2 (sets fit.loss)
    stages/             iterations, learning rates, loss weights, bounds of the three stages
    experiment/         whole-run presets (``+experiment=smoke``)
"""
from __future__ import annotations

import dataclasses
import re
from dataclasses import dataclass, field
from typing import Any, List, Optional

from hydra.core.config_store import ConfigStore
from omegaconf import MISSING

from airr.scene import MODEL_TERM_FIELDS, ModelTerms


@dataclass
class RetroreflectorConfig:
    """Initial values of the fitted parameters (docs/design-notes.md, section 2 for their meaning)."""

    a: float = 1000.0  #: diffraction lobe parameter (1/rad), larger is narrower
    c_mm: float = 0.4  #: corner size (mm)
    mu: float = 0.7  #: retroreflectance in (0, 1)


#: SceneConfig fields the fit sets itself: per capture (distance, angle), from the captures'
#: field of view (image_size_mm) and from render (resolution, spp, seed, edge_blur_mm).
SCENE_FIELDS_SET_BY_FIT = {
    "floating_distance_mm": "each capture's own (the manifest's per image)",
    "observation_angle_deg": "each capture's own (the manifest's per image)",
    "image_size_mm": "the captures' field of view (resolution x pixel pitch)",
    "resolution": "set render.resolution",
    "spp": "set render.spp",
    "seed": "set render.seed",
    "edge_blur_mm": "set render.edge_blur_mm (the fit's; the dataset's own is kept in quadrature)",
}
#: SceneConfig fields that are knobs of the model (``conf/model``): the fields of
#: :class:`airr.scene.ModelTerms`, which ModelSetting and SceneConfig both inherit.
SCENE_FIELDS_OF_THE_MODEL = MODEL_TERM_FIELDS
#: ModelSetting fields that the fit takes from ``render`` instead (one place per knob).
MODEL_FIELDS_SET_BY_RENDER = {
    "spp": "set render.spp (the fit's samples per pixel)",
    "resolution": "set render.resolution (the fit's grid; null: the captures' own)",
}


@dataclass
class SceneOverrides:
    """``conf/scene``: changes to the dataset's scene (:class:`airr.scene.SceneConfig`).

    The fit images the scene its captures were taken in (the manifest's ``scene``, or the
    inline dataset's). Each field here is a SceneConfig field of the same name, unit and
    meaning, in SceneConfig's order (see its docstring for each); ``None`` (the default)
    keeps the dataset's value, anything else replaces it, so ``scene=default`` with one line
    changes one field and nothing else. ``render.display_size_mm``, when set, wins over
    ``display_size_mm``. The SceneConfig fields not here are not the scene group's to set
    (:data:`SCENE_FIELDS_SET_BY_FIT`, :data:`SCENE_FIELDS_OF_THE_MODEL`): a key naming one
    is a one-line error saying where it belongs.

    The fields are written out so that readers and tools see the schema; a test checks that
    they and the two lists above together are SceneConfig's fields, each once, so a new
    scene field must be placed here or in one of the lists.
    """

    # SceneGeometry
    device: Optional[str] = None
    retroreflector_distance_mm: Optional[float] = None
    camera_distance_mm: Optional[float] = None
    display_size_mm: Optional[float] = None
    # SourcePattern
    edge_angle_deg: Optional[float] = None
    dark_level: Optional[float] = None
    bright_level: Optional[float] = None
    source_image: Optional[str] = None
    source_texture_resolution: Optional[int] = None
    # BeamSplitter
    bs_reflectance: Optional[float] = None
    bs_transmittance: Optional[float] = None
    # SheetProperties
    alpha: Optional[float] = None
    eta: Optional[float] = None
    lattice_azimuth_deg: Optional[float] = None
    shift_table: Optional[str] = None
    surface_reflection: Optional[bool] = None
    # PlateProperties
    mmap_height_ratio: Optional[float] = None

    def changes(self) -> dict[str, Any]:
        """The fields that are set (not None): the changes to apply to the dataset's scene."""
        return {k: v for k, v in dataclasses.asdict(self).items() if v is not None}


@dataclass
class ModelConfig(ModelTerms):
    """``conf/model``: how the fit images each capture (:class:`airr.model.ModelSetting`).

    ModelSetting's fields, with the same types and defaults, less ``spp`` and
    ``resolution``: in the fit those are ``render.spp`` and ``render.resolution``, their one
    place (:data:`MODEL_FIELDS_SET_BY_RENDER`); ``model.spp=...`` is a one-line error that
    says so. :func:`airr.fit.problem.requested_model` joins the two. The model's terms and K
    are :class:`airr.scene.ModelTerms`' fields, inherited as ModelSetting inherits them; the
    rest are written out, and a test checks them against ModelSetting's.
    """

    kind: str = "rendered"  #: rendered | analytic | auto (resolved per scene)
    oversample: int = 2  #: analytic only: convolution cells per pixel side
    label: str = ""  #: a short name for tables and charts ("" : made from the fields)
    tolerance: float = 0.01  #: kind=auto only: the MTF error allowed (select_model)


def misplaced_scene_key_hint(message: str) -> str:
    """Where a ``scene.<key>`` or ``model.<key>`` that its group does not hold belongs, or ``""``.

    ``message`` is a composition error's text (it names ``scene.<key>`` or ``model.<key>``).
    """
    m = re.search(r"\bmodel\.([A-Za-z_]\w*)", message)
    if m is not None and m.group(1) in MODEL_FIELDS_SET_BY_RENDER:
        key = m.group(1)
        return f"model.{key} is not the model group's in the fit: {MODEL_FIELDS_SET_BY_RENDER[key]}"
    m = re.search(r"\bscene\.([A-Za-z_]\w*)", message)
    if m is None:
        return ""
    key = m.group(1)
    if key in SCENE_FIELDS_OF_THE_MODEL:
        return f"scene.{key} is a knob of the model: set model.{key}"
    if key in SCENE_FIELDS_SET_BY_FIT:
        return f"scene.{key} is not the scene group's: {SCENE_FIELDS_SET_BY_FIT[key]}"
    return ""


@dataclass
class RenderConfig:
    """The fit's own (cheaper) render of the dataset's scene.

    The fit renders the captures' scene at ``resolution``² pixels over the same
    ``image_size_mm`` (so the same ROI in mm); captures are binned to that grid when their
    resolution is a multiple of it, so both go through the same estimator on the same
    pixels. ``seed`` fixes every render (common random numbers: the loss is smooth in the
    parameters and a resumed run reproduces).
    """

    #: pixels per side of the fit's renders (None: the captures' own grid); the fit's only
    #: resolution knob (conf/model has none)
    resolution: Optional[int] = 64
    spp: int = 32  #: samples per pixel of the optimiser's renders; the fit's only spp knob
    seed: int = 1  #: Monte Carlo seed of every fit render
    #: spp of the control-variate reference renders (0: off): after each optimisation round the
    #: MTF difference reference - fit spp at the estimate corrects the cheap renders
    reference_spp: int = 1024
    #: the most optimisation rounds after the first, each with a new correction; they stop
    #: once a round moves the estimate by at most ``correction_tol`` (relative, in every
    #: parameter) from where its correction was made
    correction_rounds: int = 6
    correction_tol: float = 0.003
    #: Gaussian sigma (mm) the fit adds to the source edge in its renders, with its MTF on the
    #: captures' curves: smooths the common-random-number loss the gradient steps on
    #: (docs/fitting.md, "Gradient paths"). None: 0.2 with mtf=surrogate, 0 with mtf=exact
    #: (its search did worse with it)
    edge_blur_mm: Optional[float] = None
    source_spp: int = 64  #: samples per pixel of the rendered source view (Eq. 8 denominator)
    display_size_mm: Optional[float] = None  #: override of the display size (None: the data's)
    #: a (1/rad) the fit's display is cleared for (airr.fit.problem.clearance_parameters); None:
    #: 0.4 x retroreflector.a, not below the a bounds
    clearance_a: Optional[float] = None


@dataclass
class SearchConfig:
    """Derivative-free search of ``mtf=exact`` (:mod:`airr.fit.search`)."""

    max_evals: int = 40  #: loss evaluations per search (Nelder-Mead in 2-D, Brent in 1-D)
    xatol: float = 2e-3  #: tolerance on log-parameters (relative step ~0.2 %)
    fatol: float = 1e-9  #: tolerance on the loss


@dataclass
class MTFConfig:
    """How MTF curves enter the losses (Eq. 6, 7)."""

    kind: str = "surrogate"  #: 'surrogate' (end-to-end gradients) or 'exact' (search)
    f_max_lpmm: float = 1.0  #: highest frequency of Eq. 6 and of the mean MTF (lp/mm)
    n_frequencies: int = 20  #: frequencies of the curve, evenly spaced in (0, f_max]
    oversampling: int = 4  #: ESF bins per pixel (ISO 12233)
    #: draws of the captures' own camera noise used to remove its bias from their MTF
    #: (noise adds power where the MTF is small); 0 switches the correction off
    noise_realizations: int = 32
    search: SearchConfig = field(default_factory=SearchConfig)


@dataclass
class AdamConfig:
    _target_: str = "torch.optim.Adam"
    _partial_: bool = True
    lr: float = 0.05
    betas: List[float] = field(default_factory=lambda: [0.9, 0.99])
    eps: float = 1e-8


@dataclass
class GaussNewtonConfig:
    """:class:`airr.fit.optimiser.GaussNewton`: gradient steps preconditioned by J^T J."""

    _target_: str = "airr.fit.optimiser.GaussNewton"
    _partial_: bool = True
    lr: float = 1.0
    max_step: float = 0.3
    fd_step: float = 0.02
    xtol: float = 1e-3
    damping: float = 1e-3  #: initial Levenberg-Marquardt damping (relative to diag J^T J)
    #: how the step gets the loss gradient: "autograd" (the default: reverse mode through
    #: render and surrogate MTF, end to end), "differences" (CRN forward differences of the
    #: surrogate curves, 2 J^T r, no backward pass) or "jvp" (Gauss-Newton with the Jacobian
    #: by forward-mode autograd at every accepted step)
    gradient: str = "autograd"
    #: Broyden updates of J^T J between difference Jacobians, from the trial steps' residuals
    secant: bool = True


@dataclass
class LBFGSConfig:
    _target_: str = "torch.optim.LBFGS"
    _partial_: bool = True
    lr: float = 1.0
    history_size: int = 10
    line_search_fn: Optional[str] = "strong_wolfe"
    tolerance_grad: float = 1e-9
    tolerance_change: float = 1e-12


@dataclass
class SGDConfig:
    _target_: str = "torch.optim.SGD"
    _partial_: bool = True
    lr: float = 0.05
    momentum: float = 0.8
    nesterov: bool = True


@dataclass
class JointStageConfig:
    """Stage 1: (a, c_mm) at 0 degrees over all floating distances (Eq. 6 + lambda Eq. 7)."""

    iterations: int = 8  #: optimiser steps (LBFGS: iterations) per round
    lr: Optional[float] = None  #: learning rate on (log a, log c_mm); None: optim.lr
    slope_weight: float = 400.0  #: lambda of Eq. 7 (slope in mean-MTF per 100 mm)
    eq6_all_distances: bool = False  #: Eq. 6 over every distance (beyond the paper) instead of the shortest
    a_bounds: List[float] = field(default_factory=lambda: [100.0, 20000.0])
    c_bounds_mm: List[float] = field(default_factory=lambda: [0.01, 5.0])


@dataclass
class AngleStageConfig:
    """Stage 2: a per observation angle at the shortest floating distance (Eq. 6)."""

    iterations: int = 5  #: optimiser steps (LBFGS: iterations) per round
    lr: Optional[float] = None  #: learning rate on log a; None: optim.lr
    scan_points: int = 7  #: coarse scan of log a around the start before the rounds (1: none)
    scan_step: float = 0.07  #: its spacing in log a (7 points: +-21 %)
    a_bounds: List[float] = field(default_factory=lambda: [100.0, 20000.0])


@dataclass
class ReflectanceStageConfig:
    """Stage 3: mu per observation angle from the luminance ratio (Eq. 8).

    The ratio is linear in mu, so the loss is quadratic: Newton steps on it (gradient and
    curvature by autograd through the render) converge to ``tol`` in two or three renders.
    """

    max_iterations: int = 8
    tol: float = 1e-7  #: stop when |Δmu| falls below this
    margin_mm: float = 2.0  #: bright-side pixels at least this far from the edge count


@dataclass
class StagesConfig:
    joint: JointStageConfig = field(default_factory=JointStageConfig)
    per_angle: AngleStageConfig = field(default_factory=AngleStageConfig)
    reflectance: ReflectanceStageConfig = field(default_factory=ReflectanceStageConfig)


@dataclass
class FitOptions:
    """``fit``: the loss of stages 1-2 and how every result reports its uncertainty.

    ``loss`` (``conf/loss``: ``airr-fit loss=paper`` or ``loss=likelihood``): ``paper`` is
    Eq. 6 at the shortest distance + lambda Eq. 7 (stage 1) and Eq. 6 (stage 2);
    ``likelihood`` the chi^2 of the MTF curves at every capture, each residual whitened by
    its covariance from the capture's own noise and the renders' Monte Carlo noise
    (:mod:`airr.fit.likelihood`). Either way the intervals come from that chi^2 at the
    estimate (:mod:`airr.fit.uncertainty`).
    """

    loss: str = "likelihood"  #: "likelihood" (the default: it measured better) | "paper"
    #: c_mm is identified when its interval's half-width is at most this fraction of c_mm
    identified_rel_width: float = 0.05
    interval_level: float = 0.9  #: confidence level of every ``*_interval``
    noise_draws: int = 128  #: draws of each capture's noise for its MTF covariance
    variance_seeds: int = 2  #: extra render seeds for the renders' Monte Carlo variance
    #: profile-likelihood interval of c_mm (a re-minimised on each point) beside the curvature's
    profile: bool = True
    #: how far (curvature standard errors of log c_mm) the profile extends a side not yet risen
    profile_span: float = 1.5
    #: c_mm_crb from airr.fit.cramer_rao at the estimate (the reduced model on the full-size
    #: 0-degree captures: seconds of CPU for the bundled dataset, docs/benchmarks.md, "The
    #: default fit's time"; false: c_mm_crb is null)
    crb: bool = True
    #: every capture point's curve gets its own Gaussian camera blur sigma >= 0 (mm at the
    #: image plane), profiled out of the likelihood (airr.fit.camera_blur): for photos whose
    #: focus differs from shot to shot. Needs loss=likelihood.
    camera_blur: bool = False
    #: add rendered captures' own Monte Carlo noise to the curves' covariance: captures whose
    #: manifest records the spp they were rendered at (airr-synth's); photos have none
    capture_mc_noise: bool = True


@dataclass
class DataConfig:
    """Where the captures come from.

    ``root``: a dataset folder (manifest + images, read by :func:`airr.data.load_dataset`);
    None: the bundled ``data/synthetic``. ``inline``: instead of files, a dataset rendered in
    memory from a ground truth (tests and smoke runs).
    """

    root: Optional[str] = None
    inline: Optional[Any] = None  #: InlineDataConfig as a mapping, or None


@dataclass
class InlineDataConfig:
    """A dataset rendered in memory (:func:`airr.fit.data.render_inline_dataset`)."""

    c_mm: float = 0.5
    a: List[float] = field(default_factory=lambda: [600.0])  #: per angle (one: all angles)
    mu: List[float] = field(default_factory=lambda: [0.8])  #: per angle (one: all angles)
    floating_distances_mm: List[float] = field(default_factory=lambda: [50.0, 150.0, 250.0])
    observation_angles_deg: List[float] = field(default_factory=lambda: [0.0, 20.0])
    resolution: int = 64
    spp: int = 128
    seed: int = 12345
    scene: Any = field(default_factory=dict)  #: SceneConfig fields of the captures


@dataclass
class FitConfig:
    """Primary config of ``airr-fit`` (``conf/fit.yaml``)."""

    defaults: List[Any] = field(default_factory=list)
    run_name: str = "default"  #: names the run folder (outputs/fit/<run_name>)
    data: DataConfig = MISSING
    retroreflector: RetroreflectorConfig = MISSING
    mtf: MTFConfig = MISSING
    optim: Any = MISSING
    stages: StagesConfig = MISSING
    scene: SceneOverrides = MISSING  #: changes to the dataset's scene (conf/scene)
    model: ModelConfig = MISSING  #: how the fit images it (conf/model; airr.fit.models)
    render: RenderConfig = field(default_factory=RenderConfig)
    fit: FitOptions = field(default_factory=FitOptions)  #: loss and uncertainty (conf/loss)
    resume: bool = True  #: continue from the run folder's checkpoint when it matches
    plots: bool = True
    progress: bool = True  #: tqdm bars on stderr


def register_configs() -> None:
    """Stores the schema nodes (idempotent; called on import of :mod:`airr.fit`)."""
    cs = ConfigStore.instance()
    cs.store(name="fit_schema", node=FitConfig)
    cs.store(group="data", name="data_schema", node=DataConfig)
    cs.store(group="scene", name="scene_schema", node=SceneOverrides)
    cs.store(group="model", name="model_schema", node=ModelConfig)
    cs.store(group="retroreflector", name="retroreflector_schema", node=RetroreflectorConfig)
    cs.store(group="mtf", name="mtf_schema", node=MTFConfig)
    cs.store(group="optim", name="adam_schema", node=AdamConfig)
    cs.store(group="optim", name="sgd_schema", node=SGDConfig)
    cs.store(group="optim", name="lbfgs_schema", node=LBFGSConfig)
    cs.store(group="optim", name="gauss_newton_schema", node=GaussNewtonConfig)
    cs.store(group="stages", name="stages_schema", node=StagesConfig)


register_configs()

__all__ = [
    "AdamConfig",
    "AngleStageConfig",
    "DataConfig",
    "FitConfig",
    "FitOptions",
    "InlineDataConfig",
    "GaussNewtonConfig",
    "JointStageConfig",
    "LBFGSConfig",
    "MODEL_FIELDS_SET_BY_RENDER",
    "MTFConfig",
    "ModelConfig",
    "ReflectanceStageConfig",
    "RenderConfig",
    "RetroreflectorConfig",
    "SCENE_FIELDS_OF_THE_MODEL",
    "SCENE_FIELDS_SET_BY_FIT",
    "SGDConfig",
    "SceneOverrides",
    "SearchConfig",
    "StagesConfig",
    "misplaced_scene_key_hint",
    "register_configs",
]
