# @package _global_
# A tiny, fast run on a dataset rendered in memory (tests, CI):
#   python -m airr.fit experiment=smoke
#   python -m airr.fit -m experiment=smoke render.seed=1,2 hydra/launcher=submitit_local
run_name: smoke
data:
  root: null
  inline:
    c_mm: 0.5
    a: [1200.0, 1100.0]
    mu: [0.8, 0.75]
    floating_distances_mm: [50.0, 250.0]
    observation_angles_deg: [0.0, 20.0]
    resolution: 32
    spp: 64
    seed: 12345
render:
  resolution: 32
  spp: 8
  reference_spp: 32
  source_spp: 8
stages:
  joint:
    iterations: 3
  per_angle:
    iterations: 2
  reflectance:
    max_iterations: 3
    margin_mm: 1.0
progress: false
