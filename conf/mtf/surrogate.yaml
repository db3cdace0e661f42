# The torch slanted-edge estimator on the capture's edge geometry: a smooth, differentiable
# function of the render; the default.
defaults:
  - mtf_schema
kind: surrogate
f_max_lpmm: 1.0     # Eq. 6 frequencies and the mean MTF: 0 < f <= 1 lp/mm
n_frequencies: 20
oversampling: 4
noise_realizations: 32   # remove the camera noise's bias from the captures' MTF (0: off)
