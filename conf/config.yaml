# glx: one active-learning run. Groups: system/ model/ method/ planner/.
defaults:
  - glx_schema   # typed schema (glx/config.py): wrong types fail at composition
  - _self_
  - system: cartpole
  - model: exact_gp
  - planner: lbfgsb
  - method: iglob

seed: 0
resume: false        # continue a run dir from its last completed iteration
eval_initial: false  # also score the D_init model, as iteration 0
progress: true       # tqdm bar over iterations
torch_threads: 1     # intra-op threads; the GP matrices are small (see README, Speed)

hydra:
  run:
    dir: outputs/runs/${now:%Y-%m-%d_%H-%M-%S}_${hydra:runtime.choices.method}_${hydra:runtime.choices.system}_seed${seed}
  sweep:
    dir: outputs/multirun/${now:%Y-%m-%d}/${now:%H-%M-%S}
    subdir: ${hydra.job.num}_${hydra:runtime.choices.method}_${hydra:runtime.choices.system}_seed${seed}
  job:
    chdir: false
