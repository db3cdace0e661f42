# @package _global_
# Both MTF paths on the same data, as a sweep (results in multirun/fit/compare_mtf/{0,1}):
#   airr-fit -m experiment=compare_mtf
#   airr-fit -m experiment=compare_mtf data.root=DIR hydra/launcher=joblib
run_name: compare_mtf
hydra:
  sweeper:
    params:
      mtf: surrogate,exact
