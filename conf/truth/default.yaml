# The documented default ground truth of airr-synth (schema of the fit's results.json).
# Used by:  python -m airr.synth            (truth_file defaults to this file)
#
# It goes with the scene of conf/synth.yaml: d_rr = retroreflector_distance_mm = 400 mm
# (not the default scene's 150: with 150 the camera sees the sheet beside the beam splitter beyond
# ~37 degrees at L = 50 mm, so no 40-degree capture exists; airr.data.synth.blocked_view).
# Why these values (docs/design-notes.md, sections 2 and 4; f in lp/mm at the mid-air image plane):
# - a (1/rad): the diffraction term tri(pi f R / a) cuts off at f = a / (pi R). With
#   R = d_rr + L = 450..650 mm for L = 50..250 mm, a = 1400 cuts off at 0.99 lp/mm at the
#   shortest distance (a is identifiable there from the MTF below 1 lp/mm) and at 0.69 lp/mm
#   at the longest: the reduced model's mean MTF over 0 < f <= 1 falls from 0.40 to 0.30.
#   a falls with the observation angle (the sub-apertures look smaller obliquely).
# - c_mm: corner size 0.5 mm, mean ray shift ~0.3 mm, so E[J0(2 pi f c s)] = 0.79 at
#   0.5 lp/mm (mean 0.74 over 0 < f <= 1): the shift blur is visible at every L and does not
#   change with L, which separates it from diffraction.
# - mu: retroreflectance of the active aperture, falling with angle as in measured sheets.
c_mm: 0.5
angles:
  - {observation_angle_deg: 0, a: 1400, mu: 0.85}
  - {observation_angle_deg: 10, a: 1360, mu: 0.84}
  - {observation_angle_deg: 20, a: 1280, mu: 0.81}
  - {observation_angle_deg: 30, a: 1160, mu: 0.77}
  - {observation_angle_deg: 40, a: 1000, mu: 0.70}
