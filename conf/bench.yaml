# airr-bench: speed against MTF accuracy of the model settings, airr.bench.app.
#
#   python -m airr.bench                    # bench=quick (CI, < 2 min) into outputs/bench-quick
#   OMP_WAIT_POLICY=PASSIVE python -m airr.bench bench=full out=data/benchmarks   # the committed sweep
#   python -m airr.bench model=rendered     # record a fixed setting instead of model=auto's pick
#
# The schema is airr.bench.app.BenchConfig (registered as bench_schema): unknown keys and wrong
# types are refused. `out` is relative to the directory airr-bench was started in.
defaults:
  - bench_schema
  - bench: quick       # the sweep: conf/bench/quick.yaml or full.yaml
  - model: auto        # the model whose per-scene pick is recorded ({prefix}_auto.csv)
  - override hydra/job_logging: none
  - override hydra/hydra_logging: none
  - _self_

out: outputs/bench-quick   # bench=full: pass out=data/benchmarks
prefix: ""                 # file name prefix; "" : the sweep's mode (quick_*, full_*)
auto_resolution: 64        # resolution at which the model's pick is resolved per scene
charts_only: false         # true: redraw the PNGs from the CSVs in `out` (nothing measured)

hydra:
  run:
    dir: .           # write nothing of Hydra's own into the working directory
  output_subdir: null
  job:
    chdir: false
