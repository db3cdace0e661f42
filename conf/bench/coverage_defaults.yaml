# @package _global_
# bench=coverage_defaults: the coverage study of what a user runs. Each job renders a dataset
# with airr-synth's defaults as typed (conf/synth.yaml: 128 px, 256 spp, surface ghost, five
# distances 50..250 mm, 4096-texel source; only the truth and the seed differ) and fits it with
# airr-fit's defaults as typed (arm "defaults"), then fits the same dataset with
# model=analytic (arm "analytic"); rows in <out>/coverage_rows/t<truth>_s<seed>.csv.
#
#   python -m airr.bench bench=coverage_defaults out=outputs/coverage_defaults              # 24 jobs, in turn
#   python -m airr.bench bench=coverage_defaults out=outputs/coverage_defaults hydra/launcher=local
#   python -m airr.bench bench=coverage_summary out=outputs/coverage_defaults
#
# One job: bench.coverage.truth=3 bench.coverage.seed=0 (command-line values replace the sweep).
defaults:
  - coverage
  - _self_

bench:
  coverage:
    # c a / (pi R) at L = 50 mm (R = d_rr + L = 450 mm): 0.1 .. 1.2; a from 500 to 2500 /rad at
    # 0 deg, oblique values below 600 in three truths; mu 0.5 .. 0.9; oblique angles 10 .. 40 deg
    truths:
      - {c_mm: 0.283, a: 500, mu: 0.85, oblique_deg: 15, a_oblique: 420, mu_oblique: 0.80}    # 0.10
      - {c_mm: 0.353, a: 800, mu: 0.60, oblique_deg: 20, a_oblique: 560, mu_oblique: 0.55}    # 0.20
      - {c_mm: 0.495, a: 1000, mu: 0.90, oblique_deg: 35, a_oblique: 700, mu_oblique: 0.80}   # 0.35
      - {c_mm: 0.70, a: 1250, mu: 0.85, oblique_deg: 15, a_oblique: 1150, mu_oblique: 0.82}   # 0.62
      - {c_mm: 0.754, a: 1500, mu: 0.70, oblique_deg: 25, a_oblique: 1200, mu_oblique: 0.65}  # 0.80
      - {c_mm: 0.636, a: 2000, mu: 0.50, oblique_deg: 10, a_oblique: 1900, mu_oblique: 0.48}  # 0.90
      - {c_mm: 0.68, a: 2500, mu: 0.80, oblique_deg: 40, a_oblique: 1600, mu_oblique: 0.70}   # 1.20
      - {c_mm: 2.42, a: 700, mu: 0.75, oblique_deg: 30, a_oblique: 450, mu_oblique: 0.70}     # 1.20
    distances_mm: [50, 100, 150, 200, 250]   # airr-synth's default distances
    synth_spp: 256                            # airr-synth's default spp
    synth_overrides: []                       # airr-synth as typed otherwise
    fit_overrides: [plots=false, progress=false]   # airr-fit as typed (no plots, no bars)
    main_arm: defaults
    arms:
      analytic: [model=analytic]

hydra:
  sweeper:
    params:
      bench.coverage.truth: 0,1,2,3,4,5,6,7
      bench.coverage.seed: 0,1,2
