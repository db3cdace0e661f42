# model=rendered: the Mitsuba renderer with every image-forming term (airr.model.ModelSetting).
# Valid at every observation angle. Override a knob with e.g. model.k_lobes=4
# (samples and grid: render.spp, render.resolution).
defaults:
  - model_schema
  - _self_

kind: rendered
k_lobes: 10                  # sinc² lobe truncation |a u| <= K pi
stray_paths: false           # surface reflection and the other beam-splitter branch
effective_area: true         # effective-area weight of the retro term
angle_dependent_shift: true  # shift tables at the internal angle (false: normal incidence)
diffraction: true            # ablation: the sinc² lobe
ray_shift: true              # ablation: the exit-point shift c * s
