# bench=stability: the stability of the fit itself, airr.bench.fit_stability; no sweep.
#   OMP_WAIT_POLICY=PASSIVE python -m airr.bench bench=stability out=data/benchmarks   # the committed files
# Writes data/benchmarks/stability_{fits.csv,fits.png,command.txt} (~30 min on
# the shared 2-core machine: 54 reduced fits of ~30 s). Each fit is airr-fit's default config
# (conf/fit.yaml, its optim.gradient included) reduced to stage 1 + stage 3 at 0 deg, on an
# airr-synth dataset (conf/synth.yaml's scene and camera) of 0-deg captures at the distances below.
mode: stability
sweep: false          # no model-settings sweep: only the study below
scenes: []
variants: []
stability:
  enabled: false      # the 1-D Eq. 6 study is bench=full's
fit_stability:
  enabled: true
  a: 1400.0           # base truth at 0 deg (data/synthetic's)
  c_mm: 0.5
  mu: 0.85
  distances_mm: [50, 150, 250]
  synth_spp: 256
  seeds: 3            # replicates per cell: airr-synth seed s, render.seed 1 + s
  studies: [init, spp, noise, c]
  init_factors: [0.5, 0.7, 1.0, 1.4, 2.0]   # a0 = f a; c0 = f c (same) or c / f (opposite)
  init_directions: [same, opposite]
  spps: [8, 32, 128]                       # render.spp of the fit (32: airr-fit's default)
  photons_at_bright: [20000, 2500, 500]    # camera shot noise (20000: conf/synth.yaml's)
  c_values_mm: [0.1, 0.2, 0.35, 0.5, 0.8]  # c / (pi R / a) = 0.1 .. 0.8 at R = 450 mm
