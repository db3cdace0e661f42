# Bundled ingest inputs: 800 x 800 px crops of the nine photos of a real MMAP mid-air image
# (uec-2024-09-08; MIT licence, see ../LICENSE), cut by
# scripts/make_real_inputs.py ORIGINALS_DIR --session uec-2024-09-08 with their EXIF kept
# (orientation 8: airr-ingest turns them upright). Run: airr-ingest in=data/real/uec-2024-09-08/inputs out=DIR
description: real MMAP captures, UEC 2024-09-08 (Sony ILCE-7M3, 34-35 mm, f/4, 8-bit sRGB JPEG), 800 px crops
camera:
  pixel_size_mm: 0.0059833  # 35.9 mm / 6000 px (the crops are not 6000 px wide: no sensor_width_mm)
  focal_length_mm: null     # from each file's EXIF (34 mm for L25_a0, 35 mm for the others)
  distance_mm: 300          # the lab's camera distance
  foreshortened: vertical   # the oblique views shorten the square vertically once turned upright
                            # (height / width 0.96, 0.93, 0.88, 0.84 at 15-30 deg); at 5 and 10 deg
                            # its shape cannot tell (0.98, 0.99, as at 0 deg: 0.97-0.99)
chart:
  square_side_mm: null      # the chart's square size is not known
encoding: srgb
scene:                      # the fit's scene (SceneConfig fields); the rest are its defaults
  device: mmap              # a micro-mirror array plate forms the image
  camera_distance_mm: 300   # the lab's camera distance, as in camera.distance_mm (the pitch)
images:                     # floating_distance_mm = 10 x the lab's D (cm)
  - {file: L25_a0.jpg, kind: midair, floating_distance_mm: 250, observation_angle_deg: 0}
  # the square's top and bottom sides are at 0.0 and 0.5 deg from the image axes: rejected, 2 edges
  - {file: L30_a0.jpg, kind: midair, floating_distance_mm: 300, observation_angle_deg: 0}
  - {file: L35_a0.jpg, kind: midair, floating_distance_mm: 350, observation_angle_deg: 0}
  # 5-25 deg: the square's sides are within a few degrees of the axes (their mean within 2 deg),
  # so they are rectified onto a square turned by 5 deg, where every side is measurable
  - {file: L30_a5.jpg, kind: midair, floating_distance_mm: 300, observation_angle_deg: 5}
  - {file: L30_a10.jpg, kind: midair, floating_distance_mm: 300, observation_angle_deg: 10}
  - {file: L30_a15.jpg, kind: midair, floating_distance_mm: 300, observation_angle_deg: 15}
  - {file: L30_a20.jpg, kind: midair, floating_distance_mm: 300, observation_angle_deg: 20}
  # ghost light over the square (its level runs from 0.07 to 0.15, linear): the left side's
  # dark plateau (0.075) is not the square's level (0.120): rejected, 3 edges
  - {file: L30_a25.jpg, kind: midair, floating_distance_mm: 300, observation_angle_deg: 25}
  # 30 deg: ghost light makes the square's level run from 0.07 to 0.16 (linear) across it, as
  # bright as the chart beside its left side (0.12-0.15): no threshold separates the square from
  # the chart ("no chart square found"), and the finder's refinement cannot cross the left side
  # at the middle of the square's and the chart's levels. So its corners are given by hand:
  # each side's profiles (+-42 px, as the finder's) cut at their own middle level, twice, lines
  # intersected. In the window rectified on them, the right side's contrast is 1.62 (the
  # default minimum is 2) and its dark plateau 0.29 of the range from the square's level, the
  # bottom's lit plateau 0.37 from the chart's (the default tolerance is 0.25): accepted with
  # min_contrast 1.5 (the estimator's own low-contrast limit) and level_tolerance 0.4. Still
  # rejected: the top (its levels fall by half the step along its ROI: the estimator finds no
  # edge) and the left (its lit plateau is 0.76 of the range below the chart's). 2 edges
  - {file: L30_a30.jpg, kind: midair, floating_distance_mm: 300, observation_angle_deg: 30,
     square_corners: [[212.6, 243.2], [590.6, 238.9], [591.0, 558.2], [209.2, 560.6]],
     min_contrast: 1.5, level_tolerance: 0.4}
