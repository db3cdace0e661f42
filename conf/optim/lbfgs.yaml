# torch.optim.LBFGS on the autograd gradient (through render and surrogate MTF).
defaults:
  - lbfgs_schema
_target_: torch.optim.LBFGS
_partial_: true
lr: 1.0
history_size: 10
line_search_fn: strong_wolfe
