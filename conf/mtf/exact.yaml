# The paper's way: the exact ISO 12233 estimator outside the graph (its own edge fit per
# image); stages 1-2 use a derivative-free search (Nelder-Mead in 2-D, Brent in 1-D).
defaults:
  - mtf_schema
kind: exact
f_max_lpmm: 1.0
n_frequencies: 20
oversampling: 4
noise_realizations: 32   # remove the camera noise's bias from the captures' MTF (0: off)
search:
  max_evals: 40
  xatol: 0.002
  fatol: 1.0e-09
