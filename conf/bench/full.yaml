# bench=full: the documented sweep; its files are committed in data/benchmarks (README there).
#   OMP_WAIT_POLICY=PASSIVE python -m airr.bench bench=full out=data/benchmarks
# Writes data/benchmarks/full_{sweep.csv,param_error.csv,time_vs_error.png,auto.csv,stability_*.csv,stability.png,command.txt}.
mode: full
scenes:
  # 0 deg: the analytic model is valid; the renderer's terms barely matter
  - {name: normal, floating_distance_mm: 100, observation_angle_deg: 0, a: 600, c_mm: 0.3, mu: 0.8}
  # 30 deg, L = 50 mm, large corner, narrow lobe: the shift dominates, so the
  # normal-incidence tables and the effective-area weight are visibly wrong
  - {name: oblique, floating_distance_mm: 50, observation_angle_deg: 30, a: 3000, c_mm: 1.0, mu: 0.8}
resolutions: [64, 128]
spps: [16, 64, 256]
variants:
  - {kind: rendered}                                # every image-forming term, K = 10
  - {kind: rendered, angle_dependent_shift: false}  # normal-incidence shift tables
  - {kind: rendered, effective_area: false}         # no effective-area weight
  - {kind: rendered, k_lobes: 3}                    # lobe truncated at 3 pi
  - {kind: rendered, stray_paths: true}             # + stray paths
analytic: true
mtf_methods: [exact, surrogate]
reference_spp: 1024
reference_k_lobes: 20
repeats: 2
gradient: true
param_error:         # the param_error column: a reduced airr-fit per setting on data/synthetic
  enabled: true
  data_root: null    # the bundled data/synthetic; truth: its ground_truth.yaml
  angles_deg: [0, 30]   # stage 1 at 0 deg, stages 2-3 at 30 deg (the oblique scene's angle), stage 3 at 0
  mtf_methods: [surrogate]   # airr-fit's default MTF path; the exact rows stay empty (a fit there: ~4x the time)
  variants: first    # the first variant (all terms) at every spp and resolution
stability:
  enabled: true
  seeds: 6           # captures per spp (and per c); each fitted from every start
