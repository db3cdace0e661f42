# @package _global_
# The bundled real captures (data/real/uec-2024-09-06/dataset; docs/real-captures.md):
#   airr-fit experiment=real_captures
# Their oblique views are blurrier than the default a_bounds allow at R = d_rr + L ~ 180 mm
# (the lower bound 600 /rad is where airr-synth's truths live), so a's bounds are widened;
# the fit enlarges its display to clear the lobe at the lower bound (slower renders).
data:
  root: data/real/uec-2024-09-06/dataset
stages:
  joint:
    a_bounds: [150.0, 5000.0]
  per_angle:
    a_bounds: [150.0, 5000.0]
run_name: real_captures
