# @package _global_
# The bundled real captures (data/real/uec-2024-09-06/dataset; docs/real-captures.md):
#   airr-fit experiment=real_captures
# Their oblique views are blurrier (a ~ 330 /rad at R = d_rr + L ~ 180 mm) than the display a
# fit clears by default (0.4 x the initial a), so the fit enlarges its display to clear the lobe
# at a = 150 /rad (slower renders), and a's bounds start there.
data:
  root: data/real/uec-2024-09-06/dataset
render:
  clearance_a: 150.0
stages:
  joint:
    a_bounds: [150.0, 5000.0]
  per_angle:
    a_bounds: [150.0, 5000.0]
run_name: real_captures
