system:
  _target_: glx.systems.DmcSystem
  task: finger/spin
  seed: 0
  velocity_limit:
    proximal: 21.1
    distal: 18.2
    hinge: 39.3
  exclude_joints: []
  slide_limit: 1.0
  box_low: null
  box_high: null
  grid_dims: null
  grid_bins: 10
system_name: dmc:finger/spin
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
  _target_: glx.methods.MutualInformation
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
  rollout_length: 41
  M: 0
  T: 41
  n_reference: 256
  reference_seed: 4242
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
  n_onestep: 1000
  longterm_steps: 10
  n_trajectories: 4
  trajectory_length: 60
  starts_per_trajectory: 10
  seed: 2022
  mape_eps: 1.0e-06
  reachable_n: 1000
  reachable_rollouts: 192
  reachable_seed: 2024
execution:
  replan_every: null
seed: 4
n_iter: 5
rollout_length: 41
resume: auto
eval_initial: false
progress: false
torch_threads: 1
objective: onestep_score
