# torch.optim.SGD (Nesterov momentum) on the autograd gradient.
defaults:
  - sgd_schema
_target_: torch.optim.SGD
_partial_: true
lr: 0.05
momentum: 0.8
nesterov: true
