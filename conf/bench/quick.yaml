# bench=quick: a handful of settings at a small resolution; CI runs it (tests/bench), < 2 min.
#   python -m airr.bench bench=quick out=/tmp/bench
mode: quick
scenes:
  - {name: normal, floating_distance_mm: 100, observation_angle_deg: 0, a: 600, c_mm: 0.3, mu: 0.8}
resolutions: [48]
spps: [16, 64]
variants:
  - {kind: rendered}                                # every image-forming term, K = 10
  - {kind: rendered, angle_dependent_shift: false}  # normal-incidence shift tables
analytic: true
mtf_methods: [exact, surrogate]
reference_spp: 256
reference_k_lobes: 20
repeats: 1
gradient: true
param_error:
  enabled: false     # tests/bench turns it on with a tiny fit (bench.param_error.enabled=true)
stability:
  enabled: false
