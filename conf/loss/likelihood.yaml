# @package _global_
# The statistical loss (airr-fit loss=likelihood): chi^2 of the MTF curves at every capture,
# each residual whitened by its covariance (the capture's own noise + the renders' Monte Carlo
# noise; airr/fit/likelihood.py). No slope weight: the slope is in the curves.
fit:
  loss: likelihood
