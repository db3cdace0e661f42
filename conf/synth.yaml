# airr-synth: render a dataset (airr/data/manifest.py format) from a ground truth.
#
#   python -m airr.synth                          # the bundled data/synthetic (overwrite=true to redo)
#   python -m airr.synth out=/tmp/ds spp=64 texture_resolution=2048 scene.resolution=64
#   python -m airr.synth truth_file=results.json out=refit layout=grid
#
# The schema is airr.synth.SynthConfig (registered as synth_schema): unknown keys and wrong
# types are refused. Relative paths: `out` is relative to the directory airr-synth was started
# in; `truth_file` too, falling back to the repository root (so the default works anywhere).
defaults:
  - synth_schema
  - override hydra/job_logging: none
  - override hydra/hydra_logging: none
  - _self_

truth_file: conf/truth/default.yaml  # ground truth: c_mm and per-angle a, mu
out: data/synthetic                  # the dataset folder (written atomically)
overwrite: false                     # replace an existing dataset at out
distances_mm: [50, 100, 150, 200, 250]
angles_deg: null     # observation angles; null: every angle of the truth file (0 must be one)
layout: stages       # stages: every distance at 0 deg + every angle at the shortest; grid: all
spp: 256             # samples per pixel (a fit uses fewer)
texture_resolution: 4096   # texels per side of the source edge texture (the fit's default 2048)
seed: 0              # Monte Carlo seeds (seed*1000 + i) and camera noise
noise:               # airr.data.synth.NoiseConfig
  photons_at_bright: 20000   # mean photoelectrons of a pixel at the source's bright level
  read_noise_e: 3.0          # Gaussian read noise (e-)
  bits: 16                   # quantisation depth (8..16)
  black_level: 64            # code offset
  headroom: 0.8              # the brightest clean pixel at this fraction of the range
  shot_noise: true
scene:               # airr.scene.SceneConfig: the shared scene (written to the manifest)
  # 400, not the default scene's 150: with 150 mm the camera at +40 deg and L = 50 mm sees the sheet
  # beside the beam splitter (no mid-air image; airr.data.synth.blocked_view refuses it).
  retroreflector_distance_mm: 400
  image_size_mm: 12.8
  resolution: 128
  edge_angle_deg: 5
  dark_level: 0.1
  bright_level: 1.0
  bs_reflectance: 0.5
  bs_transmittance: 0.5
  alpha: 0.1
  eta: 1.49
  surface_reflection: true   # add the sheet's surface-reflection ghost to the mid-air images (real captures hold it)

hydra:
  run:
    dir: .           # write nothing of Hydra's own into the working directory
  output_subdir: null
  job:
    chdir: false
