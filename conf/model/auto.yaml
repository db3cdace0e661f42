# model=auto: per scene, airr.model.resolve_setting runs airr.model.select_model, which picks
# the cheapest candidate (analytic at 0 deg; the renderer at 16-1024 spp with normal-incidence
# or angle-dependent shift tables, K = 10 or 20) whose max |MTF - MTF_ref| for f <= 1 lp/mm against a
# 1024-spp, K = 20 render stays within `tolerance`, and says which and why.
defaults:
  - model_schema
  - _self_

kind: auto
tolerance: 0.01        # raised to the reference's own noise floor where it is below it
