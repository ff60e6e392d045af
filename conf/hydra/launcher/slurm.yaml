# A Slurm cluster through submitit: one job per run, one CPU and one torch thread each.
#   python -m glx -m hydra/launcher=slurm hydra.launcher.partition=<yours> \
#     system=reacher3 method=sepa,info,glob,iglob seed='range(20)'
# Every option of hydra-submitit-launcher's submitit_slurm can be overridden
# (python -m glx hydra/launcher=slurm --cfg hydra -p hydra.launcher lists them).
defaults:
  - submitit_slurm

partition: null          # your cluster's partition (null: its default)
timeout_min: 120         # per job; a 3-link reacher Info run takes ~1-2 min here
cpus_per_task: 1         # glx runs on one core (torch_threads=1)
mem_gb: 4                # peak RSS stays below 1.1 GB on the paper's systems
nodes: 1
tasks_per_node: 1
array_parallelism: 64    # jobs of the sweep's array running at once
setup:                   # before each job: one thread for every math library
  - export OMP_NUM_THREADS=1 MKL_NUM_THREADS=1 MUJOCO_GL=disable
