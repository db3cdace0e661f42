# Slurm through submitit, sized for one fit per job (a fit needs ~2 cores, < 2 GB):
#   airr-fit -m hydra/launcher=slurm hydra.launcher.partition=NAME mtf=surrogate,exact
defaults:
  - submitit_slurm
timeout_min: 30
cpus_per_task: 2
mem_gb: 4
nodes: 1
tasks_per_node: 1
