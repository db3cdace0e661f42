# model=analytic: the reduced model of docs/design-notes.md, section 4 (airr.reduced), observation angle 0
# only (airr.model.render refuses any other scene). Microseconds per MTF curve, differentiable.
defaults:
  - model_schema
  - _self_

kind: analytic
k_lobes: 10
effective_area: true
diffraction: true
ray_shift: true
oversample: 2          # convolution cells per pixel side (error ~1e-5 of the image)
