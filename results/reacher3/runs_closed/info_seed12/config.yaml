system:
  _target_: glx.systems.MjcfSystem
  xml_path: reacher3
  frame_skip: 1
  velocity_limit: 10.0
  grid_bins:
  - 20
  - 20
  - 20
  - 10
  - 10
  - 10
system_name: reacher3
model:
  _target_: glx.models.ExactGPModel
  target: next
  drop_invariant: false
  lengthscale_bounds:
  - 0.05
  - 50.0
  outputscale_bounds:
  - 0.001
  - 1000.0
  noise_bounds:
  - 1.0e-06
  - 0.1
  fit_maxiter: 500
  fitter: batched
  fit_starts: 3
  fit_warm_above: 500
method:
  _target_: glx.methods.Info
  planner:
    _target_: glx.planning.LbfgsbPlanner
    restarts: 8
    maxiter: 200
    ftol: 1.0e-09
    gtol: 1.0e-06
    maxcor: 10
    least_squares: lm
    lm_restarts: 8
    lm_maxiter: 100
    lm_ftol: 1.0e-10
    ms_maxiter: 20
    ms_ftol: 1.0e-10
    ms_dtol: 1.0e-08
  rollout_length: 61
  T: 61
  objective: entropy_sum
  noise_floor: 0.0
planner:
  _target_: glx.planning.LbfgsbPlanner
  restarts: 8
  maxiter: 200
  ftol: 1.0e-09
  gtol: 1.0e-06
  maxcor: 10
  least_squares: lm
  lm_restarts: 8
  lm_maxiter: 100
  lm_ftol: 1.0e-10
  ms_maxiter: 20
  ms_ftol: 1.0e-10
  ms_dtol: 1.0e-08
evaluation:
  n_onestep: 5000
  longterm_steps: 20
  n_trajectories: 8
  trajectory_length: 100
  starts_per_trajectory: 10
  seed: 2022
  mape_eps: 1.0e-06
  reachable_n: 1000
  reachable_rollouts: 192
  reachable_seed: 2024
execution:
  replan_every: 10
seed: 12
n_iter: 7
rollout_length: 61
resume: auto
eval_initial: false
progress: false
torch_threads: 1
objective: onestep_score
