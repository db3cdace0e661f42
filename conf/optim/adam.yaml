# torch.optim.Adam on the autograd gradient; raise stages.*.iterations (e.g. 40) with it.
defaults:
  - adam_schema
_target_: torch.optim.Adam
_partial_: true
lr: 0.05
betas: [0.9, 0.99]
