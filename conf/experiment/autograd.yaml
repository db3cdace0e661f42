# @package _global_
# The end-to-end autograd path: Levenberg-Marquardt steps on the gradient through render and
# surrogate MTF (instead of common-random-number differences of the surrogate curves):
#   airr-fit experiment=autograd
run_name: autograd
optim:
  gradient: autograd
  damping: 0.3
stages:
  joint:
    iterations: 10
