# Primary config of airr-fit (python -m airr.fit). Schema: airr/fit/config.py (FitConfig);
# a misspelt key or a wrong type is a one-line error. Groups mirror the package.
defaults:
  - fit_schema               # the structured schema (dataclasses in the ConfigStore)
  - data: bundled            # where the captures come from (data.root=DIR for a folder)
  - scene: default           # the dataset's scene, changed only where conf/scene/NAME says (mmap: read as a plate)
  - model: rendered          # how the fit images it: rendered | analytic (0 deg) | auto
  - retroreflector: default  # initial a, c_mm, mu
  - mtf: surrogate           # surrogate (default) | exact (the paper's, with a search)
  - optim: gauss_newton      # optimiser of stages 1-2: gauss_newton | lbfgs | adam | sgd
  - stages: default          # iterations, loss weight, bounds of the three stages
  - loss: likelihood         # loss of stages 1-2: likelihood (chi^2 of the curves) | paper (Eq. 6 + lambda Eq. 7)
  - _self_
  - experiment: null         # +experiment=NAME presets (conf/experiment/), applied last

run_name: default            # the run folder is outputs/fit/${run_name}
resume: true                 # continue from the run folder's checkpoint.json
plots: true
progress: true

# The fit's own, cheaper render of the captures' scene (same field of view).
render:
  resolution: 64             # 0.2 mm pixels over 12.8 mm: Nyquist 2.5 lp/mm >= f_max (null: the captures' grid)
  spp: 32                    # the optimiser's renders (common random numbers, seed below)
  seed: 1
  reference_spp: 1024        # control variate: MTF(1024 spp) - MTF(32 spp) at the estimate
  correction_rounds: 6        # at most; each: a new correction at the estimate, then a short round,
  correction_tol: 0.003       # until a round moves the estimate by at most this (relative) from its correction
  edge_blur_mm: null         # sigma of the fit's source-edge blur (its MTF on the captures' curves);
                             # null: 0.2 mm with mtf=surrogate, 0 with mtf=exact
  source_spp: 64             # the direct source view (denominator of Eq. 8)
  display_size_mm: null
  clearance_a: null          # a (1/rad) the display is cleared for: the lobe reaches no display edge above it;
                             # null: 0.4 x retroreflector.a (the a bounds are far wider: clearing them would need a huge display)

# The loss (conf/loss sets fit.loss) and the uncertainty of every result (airr/fit/config.py FitOptions).
fit:
  identified_rel_width: 0.05 # c_identified: the 90 % interval's half-width <= this fraction of c_mm
  interval_level: 0.9        # confidence level of every *_interval
  noise_draws: 128           # draws of each capture's own noise: the covariance of its MTF
  variance_seeds: 2          # extra render seeds: the renders' Monte Carlo variance
  profile: true              # profile-likelihood interval of c_mm (a re-minimised per point)
  profile_span: 1.5          # a side not yet risen is extended by this many curvature standard errors
  crb: true                  # c_mm_crb by airr.fit.cramer_rao at the estimate (~5 s of CPU here; false: null)
  camera_blur: false         # each capture point its own Gaussian camera blur (a nuisance, profiled out): photos
                             # whose focus differs shot to shot (airr/fit/camera_blur.py); needs loss=likelihood
  capture_mc_noise: true     # rendered captures' own Monte Carlo noise in the covariance (their manifest's generator.spp)

# The model's knobs (conf/model, airr.fit.config.ModelConfig) reach every fit render, at
# render.spp samples on the render.resolution grid (their only place: conf/model has no spp or
# resolution). model=analytic images 0 deg only: oblique angles use the renderer with the
# same knobs (logged, and in results.json's `model`). model=auto picks per capture
# (airr.model.select_model at the retroreflector/ initial values, within model.tolerance).

hydra:
  run:
    dir: outputs/fit/${run_name}
  sweep:
    dir: multirun/fit/${run_name}
    subdir: ${hydra.job.num}
  job:
    name: airr-fit
