# written by airr-ingest (airr.data.ingest); format: airr/data/manifest.py
version: 1
description: real MMAP captures, UEC 2024-09-08 (Sony ILCE-7M3, 34-35 mm, f/4, 8-bit sRGB JPEG), 800 px crops
scene:
  image_size_mm: 5.798673
  resolution: 128
  device: mmap
  camera_distance_mm: 300
image_defaults:
  encoding: linear
  scale: 1.0
source_captures: false
pixel_pitch_rtol: 0.035
images:
- file: L25_a0_top.png
  kind: midair
  observation_angle_deg: 0.0
  pixel_pitch_mm: 0.04681052
  shot: L25_a0
  edge: top
  floating_distance_mm: 250.0
  mean_mtf_stderr: 0.021098
- file: L25_a0_right.png
  kind: midair
  observation_angle_deg: 0.0
  pixel_pitch_mm: 0.04681052
  shot: L25_a0
  edge: right
  floating_distance_mm: 250.0
  mean_mtf_stderr: 0.021098
- file: L25_a0_bottom.png
  kind: midair
  observation_angle_deg: 0.0
  pixel_pitch_mm: 0.04681052
  shot: L25_a0
  edge: bottom
  floating_distance_mm: 250.0
  mean_mtf_stderr: 0.021098
- file: L25_a0_left.png
  kind: midair
  observation_angle_deg: 0.0
  pixel_pitch_mm: 0.04681052
  shot: L25_a0
  edge: left
  floating_distance_mm: 250.0
  mean_mtf_stderr: 0.021098
- file: L30_a0_right.png
  kind: midair
  observation_angle_deg: 0.0
  pixel_pitch_mm: 0.04530213
  shot: L30_a0
  edge: right
  floating_distance_mm: 300.0
  mean_mtf_stderr: 0.025173
- file: L30_a0_left.png
  kind: midair
  observation_angle_deg: 0.0
  pixel_pitch_mm: 0.04530213
  shot: L30_a0
  edge: left
  floating_distance_mm: 300.0
  mean_mtf_stderr: 0.025173
- file: L35_a0_top.png
  kind: midair
  observation_angle_deg: 0.0
  pixel_pitch_mm: 0.04530213
  shot: L35_a0
  edge: top
  floating_distance_mm: 350.0
  mean_mtf_stderr: 0.011913
- file: L35_a0_right.png
  kind: midair
  observation_angle_deg: 0.0
  pixel_pitch_mm: 0.04530213
  shot: L35_a0
  edge: right
  floating_distance_mm: 350.0
  mean_mtf_stderr: 0.011913
- file: L35_a0_bottom.png
  kind: midair
  observation_angle_deg: 0.0
  pixel_pitch_mm: 0.04530213
  shot: L35_a0
  edge: bottom
  floating_distance_mm: 350.0
  mean_mtf_stderr: 0.011913
- file: L35_a0_left.png
  kind: midair
  observation_angle_deg: 0.0
  pixel_pitch_mm: 0.04530213
  shot: L35_a0
  edge: left
  floating_distance_mm: 350.0
  mean_mtf_stderr: 0.011913
- file: L30_a5_top.png
  kind: midair
  observation_angle_deg: 5.0
  pixel_pitch_mm: 0.04530213
  shot: L30_a5
  edge: top
  floating_distance_mm: 300.0
  mean_mtf_stderr: 0.021591
- file: L30_a5_right.png
  kind: midair
  observation_angle_deg: 5.0
  pixel_pitch_mm: 0.04530213
  shot: L30_a5
  edge: right
  floating_distance_mm: 300.0
  mean_mtf_stderr: 0.021591
- file: L30_a5_bottom.png
  kind: midair
  observation_angle_deg: 5.0
  pixel_pitch_mm: 0.04530213
  shot: L30_a5
  edge: bottom
  floating_distance_mm: 300.0
  mean_mtf_stderr: 0.021591
- file: L30_a5_left.png
  kind: midair
  observation_angle_deg: 5.0
  pixel_pitch_mm: 0.04530213
  shot: L30_a5
  edge: left
  floating_distance_mm: 300.0
  mean_mtf_stderr: 0.021591
- file: L30_a10_top.png
  kind: midair
  observation_angle_deg: 10.0
  pixel_pitch_mm: 0.04530213
  shot: L30_a10
  edge: top
  floating_distance_mm: 300.0
  mean_mtf_stderr: 0.019616
- file: L30_a10_right.png
  kind: midair
  observation_angle_deg: 10.0
  pixel_pitch_mm: 0.04530213
  shot: L30_a10
  edge: right
  floating_distance_mm: 300.0
  mean_mtf_stderr: 0.019616
- file: L30_a10_bottom.png
  kind: midair
  observation_angle_deg: 10.0
  pixel_pitch_mm: 0.04530213
  shot: L30_a10
  edge: bottom
  floating_distance_mm: 300.0
  mean_mtf_stderr: 0.019616
- file: L30_a10_left.png
  kind: midair
  observation_angle_deg: 10.0
  pixel_pitch_mm: 0.04530213
  shot: L30_a10
  edge: left
  floating_distance_mm: 300.0
  mean_mtf_stderr: 0.019616
- file: L30_a15_top.png
  kind: midair
  observation_angle_deg: 15.0
  pixel_pitch_mm: 0.04530213
  shot: L30_a15
  edge: top
  floating_distance_mm: 300.0
  mean_mtf_stderr: 0.020536
- file: L30_a15_right.png
  kind: midair
  observation_angle_deg: 15.0
  pixel_pitch_mm: 0.04530213
  shot: L30_a15
  edge: right
  floating_distance_mm: 300.0
  mean_mtf_stderr: 0.020536
- file: L30_a15_bottom.png
  kind: midair
  observation_angle_deg: 15.0
  pixel_pitch_mm: 0.04530213
  shot: L30_a15
  edge: bottom
  floating_distance_mm: 300.0
  mean_mtf_stderr: 0.020536
- file: L30_a15_left.png
  kind: midair
  observation_angle_deg: 15.0
  pixel_pitch_mm: 0.04530213
  shot: L30_a15
  edge: left
  floating_distance_mm: 300.0
  mean_mtf_stderr: 0.020536
- file: L30_a20_top.png
  kind: midair
  observation_angle_deg: 20.0
  pixel_pitch_mm: 0.04530213
  shot: L30_a20
  edge: top
  floating_distance_mm: 300.0
  mean_mtf_stderr: 0.02845
- file: L30_a20_right.png
  kind: midair
  observation_angle_deg: 20.0
  pixel_pitch_mm: 0.04530213
  shot: L30_a20
  edge: right
  floating_distance_mm: 300.0
  mean_mtf_stderr: 0.02845
- file: L30_a20_bottom.png
  kind: midair
  observation_angle_deg: 20.0
  pixel_pitch_mm: 0.04530213
  shot: L30_a20
  edge: bottom
  floating_distance_mm: 300.0
  mean_mtf_stderr: 0.02845
- file: L30_a20_left.png
  kind: midair
  observation_angle_deg: 20.0
  pixel_pitch_mm: 0.04530213
  shot: L30_a20
  edge: left
  floating_distance_mm: 300.0
  mean_mtf_stderr: 0.02845
- file: L30_a25_top.png
  kind: midair
  observation_angle_deg: 25.0
  pixel_pitch_mm: 0.04530213
  shot: L30_a25
  edge: top
  floating_distance_mm: 300.0
  mean_mtf_stderr: 0.024851
- file: L30_a25_right.png
  kind: midair
  observation_angle_deg: 25.0
  pixel_pitch_mm: 0.04530213
  shot: L30_a25
  edge: right
  floating_distance_mm: 300.0
  mean_mtf_stderr: 0.024851
- file: L30_a25_bottom.png
  kind: midair
  observation_angle_deg: 25.0
  pixel_pitch_mm: 0.04530213
  shot: L30_a25
  edge: bottom
  floating_distance_mm: 300.0
  mean_mtf_stderr: 0.024851
- file: L30_a30_right.png
  kind: midair
  observation_angle_deg: 30.0
  pixel_pitch_mm: 0.04530213
  shot: L30_a30
  edge: right
  floating_distance_mm: 300.0
  mean_mtf_stderr: 0.020921
- file: L30_a30_bottom.png
  kind: midair
  observation_angle_deg: 30.0
  pixel_pitch_mm: 0.04530213
  shot: L30_a30
  edge: bottom
  floating_distance_mm: 300.0
  mean_mtf_stderr: 0.020921
generator:
  program: airr-ingest
  roi_size_px: 128
  encoding: srgb
  captures: captures.yaml
