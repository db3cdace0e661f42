# @package _global_
# bench=coverage: the coverage study (airr.bench.coverage) as a Hydra multirun, one job per
# truth and seed; each job renders an airr-synth dataset, fits it with airr-fit and records
# the error, the reported interval, c_identified and the Cramer-Rao bound at the truth in
# <out>/coverage_rows/t<truth>_s<seed>.csv. Then bench=coverage_summary.
#
#   python -m airr.bench bench=coverage out=outputs/coverage                 # 18 jobs, one after another
#   python -m airr.bench bench=coverage out=outputs/coverage hydra/launcher=local   # submitit, local processes
#   python -m airr.bench bench=coverage out=outputs/coverage hydra/launcher=slurm hydra.launcher.partition=NAME
#   python -m airr.bench bench=coverage_summary out=outputs/coverage
#
# One job (truth 3, seed 0) measured on the shared 2-core machine at load ~10: 93 s with the
# fit_overrides below (dataset 8 s, airr-fit 73 s, bound 11 s), so 18 jobs ~28 min there;
# 385 s with airr-fit's default rendered model at 0 deg (drop model=analytic; fit 337 s).
# One job only: bench.coverage.truth=0 bench.coverage.seed=0 (command-line values replace
# the sweep below).
bench:
  mode: coverage
  sweep: false
  scenes: []
  variants: []
  stability:
    enabled: false
  coverage:
    enabled: true
    # c a / (pi R) at L = 50 mm (R = d_rr + L = 450 mm) with a = 1400: 0.1, 0.2, 0.35, 0.5, 0.8, 1.2
    truths:
      - {c_mm: 0.101, a: 1400, mu: 0.85, a_oblique: 1160, mu_oblique: 0.77}
      - {c_mm: 0.202, a: 1400, mu: 0.85, a_oblique: 1160, mu_oblique: 0.77}
      - {c_mm: 0.3534, a: 1400, mu: 0.85, a_oblique: 1160, mu_oblique: 0.77}
      - {c_mm: 0.5049, a: 1400, mu: 0.85, a_oblique: 1160, mu_oblique: 0.77}
      - {c_mm: 0.8078, a: 1400, mu: 0.85, a_oblique: 1160, mu_oblique: 0.77}
      - {c_mm: 1.2117, a: 1400, mu: 0.85, a_oblique: 1160, mu_oblique: 0.77}
    distances_mm: [50, 150, 250]   # 0 deg; the slope in L separates c from a
    oblique_deg: 30                # one oblique angle at the shortest distance (stages 2, 3)
    synth_spp: 64                  # the captures' renders (their Monte Carlo noise is in the bound)
    synth_overrides: [scene.resolution=64, texture_resolution=2048]   # 64^2 px of 0.2 mm
    # airr-fit as typed otherwise; model=analytic: the reduced model at 0 deg (the renderer at
    # 30 deg), 4x faster than the default rendered fit, and the model the bound uses
    fit_overrides: [plots=false, progress=false, model=analytic]
    keep_datasets: false

hydra:
  mode: MULTIRUN
  sweeper:
    params:
      bench.coverage.truth: 0,1,2,3,4,5
      bench.coverage.seed: 0,1,2
  sweep:
    dir: ${out}/coverage_jobs/hydra
    subdir: ${hydra.job.num}
