# glx: one active-learning run. Groups: system/ model/ method/ planner/.
defaults:
  - glx_schema   # typed schema (glx/config.py): wrong types fail at composition
  - _self_
  - system: cartpole
  - model: exact_gp
  - planner: lbfgsb
  - method: iglob
  - override hydra/help: glx   # `python -m glx --help` (conf/hydra/help/glx.yaml)

seed: 0
resume: false        # true: continue this run dir (same settings); auto: where a checkpoint exists
eval_initial: false  # also score the D_init model, as iteration 0
progress: true       # tqdm bar over iterations
torch_threads: 1     # intra-op threads; the GP matrices are small (docs/performance.md)
objective: onestep_score  # what python -m glx returns (for sweepers): a final record's value

# How a plan is executed (glx.execution): null = open loop, the paper's (the whole
# rollout as planned); k = re-plan from the observed state every k steps, the model
# conditioned on the iteration's new transitions (hyperparameters held)
execution:
  replan_every: null

# Evaluation (paper §IV.B); each system file overrides the entries that differ.
evaluation:
  n_onestep: 1250            # N1: uniform one-step samples of the box (eqs. 20, 21)
  longterm_steps: 10         # K: steps of each long-term mean rollout (eqs. 22-24)
  n_trajectories: 6          # N2: fixed test trajectories
  trajectory_length: 60      # steps of each test trajectory
  starts_per_trajectory: 10  # N3: start states on each test trajectory
  seed: 2022                 # the evaluation data depend on this seed alone
  mape_eps: 1.0e-6           # floor of |true| in MAPE (eqs. 21, 24)
  # beside the paper's box, states the system visits within an iteration's rollout from
  # x0 under broad random excitation (glx.evaluation.reachable): 0 leaves them out
  reachable_n: 1000          # one-step samples (long-term starts: N2 x N3 of them)
  reachable_rollouts: 192    # excitation rollouts they are drawn from
  reachable_seed: 2024       # their own seed

hydra:
  run:
    dir: outputs/runs/${now:%Y-%m-%d_%H-%M-%S}_${glx_run_name:${hydra:runtime.choices.method},${system_name},${seed}}
  sweep:
    dir: outputs/multirun/${now:%Y-%m-%d}/${now:%H-%M-%S}
    subdir: ${hydra.job.num}_${glx_run_name:${hydra:runtime.choices.method},${system_name},${seed}}
  job:
    chdir: false
  # a resumed launch keeps the .hydra/ files of the launch that started the run
  output_subdir: ${glx_hydra_subdir:${hydra.runtime.output_dir},${resume}}
