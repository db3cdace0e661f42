# airr-plan: the Cramer-Rao bound of a capture plan and the added capture that lowers
# sigma_c most (airr/plan.py; the bound: airr.fit.information.cramer_rao_plan).
#
#   python -m airr.plan                                   # the airr-synth plan below
#   python -m airr.plan c_mm=0.2 distances_mm=[50,250] candidates_mm=[100,150]
#   python -m airr.plan spp=256 out=plan.json             # synthetic captures at 256 spp
#
# The schema is airr.plan.PlanConfig (registered as plan_schema): unknown keys and wrong
# types are refused. No dataset is read: the reduced model synthesises the expected images.
defaults:
  - plan_schema
  - override hydra/job_logging: none
  - override hydra/hydra_logging: none
  - _self_

# the guess, at 0 degrees
a: 1400              # diffraction parameter (1/rad), > 2 * scene.k_lobes
c_mm: 0.5            # corner size (mm), > 0
mu: 0.85             # retroreflectance, in (0, 1]
# the plan
distances_mm: [50, 100, 150, 200, 250]   # floating distances of the 0-degree captures
angles_deg: [0]      # observation angles (0 must be one; only 0 enters the bound)
exposures: null      # per distance, factor on noise.photons_at_bright (null: 1 each)
spp: null            # samples per pixel if the captures are renders (adds Monte Carlo noise)
# what to try: one more 0-degree capture at each of these distances, or exposure_factor
# times the photons at each planned distance
candidates_mm: [75, 125, 175, 225, 300, 400]
exposure_factor: 2.0
oversample: null     # reduced model's cells per pixel (null: chosen per distance)
out: null            # write the figures as JSON here (relative to the start directory)
noise:               # airr.data.synth.NoiseConfig: the camera of airr-synth
  photons_at_bright: 20000   # mean photoelectrons of a pixel at the source's bright level
  read_noise_e: 3.0          # Gaussian read noise (e-)
  bits: 16                   # quantisation depth (8..16)
  black_level: 64            # code offset
  headroom: 0.8              # the brightest pixel (the bright level) at this fraction of the range
  shot_noise: true
scene:               # airr.render.scene.SceneConfig: the scene of conf/synth.yaml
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

hydra:
  run:
    dir: .
  output_subdir: null
  job:
    chdir: false
