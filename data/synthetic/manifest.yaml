# AIRR capture manifest (format: airr/data/manifest.py). Written by airr-synth.
version: 1
description: synthetic AIRR captures rendered by airr-synth; see README.md
scene:
  retroreflector_distance_mm: 400.0
  camera_distance_mm: 400.0
  image_size_mm: 12.8
  display_size_mm: 120.0
  resolution: 128
  edge_angle_deg: 5.0
  dark_level: 0.1
  bright_level: 1.0
  bs_reflectance: 0.5
  bs_transmittance: 0.5
  alpha: 0.1
  eta: 1.49
  lattice_azimuth_deg: 0.0
  k_lobes: 10.0
  diffraction: true
  ray_shift: true
  effective_area: true
  angle_dependent_shift: true
  stray_paths: false
  surface_reflection: false  # rendered before airr-synth added the surface ghost (python -m airr.synth overwrite=true adds it)
images:
- file: source_a00.png
  kind: source
  observation_angle_deg: 0.0
  pixel_pitch_mm: 0.1
  encoding: linear
  black_level: 64
  scale: 1.25
- file: source_a10.png
  kind: source
  observation_angle_deg: 10.0
  pixel_pitch_mm: 0.1
  encoding: linear
  black_level: 64
  scale: 1.25
- file: source_a20.png
  kind: source
  observation_angle_deg: 20.0
  pixel_pitch_mm: 0.1
  encoding: linear
  black_level: 64
  scale: 1.25
- file: source_a30.png
  kind: source
  observation_angle_deg: 30.0
  pixel_pitch_mm: 0.1
  encoding: linear
  black_level: 64
  scale: 1.25
- file: source_a40.png
  kind: source
  observation_angle_deg: 40.0
  pixel_pitch_mm: 0.1
  encoding: linear
  black_level: 64
  scale: 1.25
- file: midair_L050_a00.png
  kind: midair
  floating_distance_mm: 50.0
  observation_angle_deg: 0.0
  pixel_pitch_mm: 0.1
  encoding: linear
  black_level: 64
  scale: 1.25
- file: midair_L100_a00.png
  kind: midair
  floating_distance_mm: 100.0
  observation_angle_deg: 0.0
  pixel_pitch_mm: 0.1
  encoding: linear
  black_level: 64
  scale: 1.25
- file: midair_L150_a00.png
  kind: midair
  floating_distance_mm: 150.0
  observation_angle_deg: 0.0
  pixel_pitch_mm: 0.1
  encoding: linear
  black_level: 64
  scale: 1.25
- file: midair_L200_a00.png
  kind: midair
  floating_distance_mm: 200.0
  observation_angle_deg: 0.0
  pixel_pitch_mm: 0.1
  encoding: linear
  black_level: 64
  scale: 1.25
- file: midair_L250_a00.png
  kind: midair
  floating_distance_mm: 250.0
  observation_angle_deg: 0.0
  pixel_pitch_mm: 0.1
  encoding: linear
  black_level: 64
  scale: 1.25
- file: midair_L050_a10.png
  kind: midair
  floating_distance_mm: 50.0
  observation_angle_deg: 10.0
  pixel_pitch_mm: 0.1
  encoding: linear
  black_level: 64
  scale: 1.25
- file: midair_L050_a20.png
  kind: midair
  floating_distance_mm: 50.0
  observation_angle_deg: 20.0
  pixel_pitch_mm: 0.1
  encoding: linear
  black_level: 64
  scale: 1.25
- file: midair_L050_a30.png
  kind: midair
  floating_distance_mm: 50.0
  observation_angle_deg: 30.0
  pixel_pitch_mm: 0.1
  encoding: linear
  black_level: 64
  scale: 1.25
- file: midair_L050_a40.png
  kind: midair
  floating_distance_mm: 50.0
  observation_angle_deg: 40.0
  pixel_pitch_mm: 0.1
  encoding: linear
  black_level: 64
  scale: 1.25
generator:
  tool: airr-synth
  spp: 256
  texture_resolution: 4096
  layout: stages
  seed: 0
  noise:
    photons_at_bright: 20000.0
    read_noise_e: 3.0
    bits: 16
    black_level: 64
    headroom: 0.8
    shot_noise: true
  gain_counts_per_electron: 2.61884
