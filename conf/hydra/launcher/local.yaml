# Local parallel jobs through submitit (one process per job; Dr.Jit state not shared):
#   airr-fit -m hydra/launcher=local experiment=smoke render.seed=1,2
defaults:
  - submitit_local
timeout_min: 30
cpus_per_task: 1
