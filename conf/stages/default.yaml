# The paper's three stages (airr/fit/stages.py).
defaults:
  - stages_schema
joint:                  # stage 1: a, c_mm at 0 deg over all floating distances
  iterations: 8         # optimiser steps per round (rounds: 1 + up to render.correction_rounds)
  lr: null              # null: optim.lr
  slope_weight: 400.0   # lambda of Eq. 6 + lambda Eq. 7 (slopes per 100 mm)
  eq6_all_distances: false  # true: Eq. 6 over every distance (beyond the paper; more data for c)
  a_bounds: [100.0, 20000.0]   # wide enough for any physical sheet; an estimate within 1 % of a bound is flagged
  c_bounds_mm: [0.01, 5.0]
per_angle:              # stage 2: a per angle at the shortest distance, c_mm fixed
  iterations: 5
  lr: null
  scan_points: 7        # coarse scan of log a (+-21 %) first: oblique curves have side minima
  scan_step: 0.07
  a_bounds: [100.0, 20000.0]
reflectance:            # stage 3: mu per angle from the luminance ratio (Gauss-Newton)
  max_iterations: 8
  tol: 1.0e-07
  margin_mm: 2.0        # bright-side pixels at least this far from the edge
