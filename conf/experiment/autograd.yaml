# @package _global_
# The end-to-end autograd path: Levenberg-Marquardt steps on the reverse-mode gradient
# through render and surrogate MTF (instead of common-random-number differences of the
# surrogate curves), with more steps per round (its noisy gradient rarely meets xtol):
#   airr-fit experiment=autograd
# Measured (README): passes on data/synthetic at render.seed 1, 2, 3 and on the fresh truth
# of benchmarks/bench_fit.py, about 1.5x slower than the default; c -7 % on the small fresh
# dataset of tests/fit/test_run.py (the default: -1.4 %).
run_name: autograd
optim:
  gradient: autograd
stages:
  joint:
    iterations: 16
  per_angle:
    iterations: 10
