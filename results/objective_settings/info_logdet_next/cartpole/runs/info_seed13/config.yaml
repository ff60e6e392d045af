system:
  _target_: glx.systems.CartPole
  m1: 0.5
  m2: 0.5
  l: 0.6
  b: 0.2
  g: 9.82
  u_max: 3.5
  dt: 0.1
  substeps: 10
  x0:
  - 0.0
  - 0.0
  - 0.0
  - 0.0
  box_low:
  - -20.0
  - -10.0
  - -3.141592653589793
  - -10.0
  box_high:
  - 20.0
  - 10.0
  - 3.141592653589793
  - 10.0
  grid_dims:
  - ydot
  - theta
  - thetadot
  grid_bins:
  - 10
  - 20
  - 10
  invariant_features:
  - 'y'
system_name: cartpole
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
  rollout_length: 41
  T: 41
  objective: logdet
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
  n_onestep: 1250
  longterm_steps: 10
  n_trajectories: 6
  trajectory_length: 60
  starts_per_trajectory: 10
  seed: 2022
  mape_eps: 1.0e-06
  reachable_n: 1000
  reachable_rollouts: 192
  reachable_seed: 2024
execution:
  replan_every: null
seed: 13
n_iter: 4
rollout_length: 41
resume: auto
eval_initial: false
progress: false
torch_threads: 1
objective: onestep_score
