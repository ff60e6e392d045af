# @package _global_
# The paper's cart-pole (§IV.A.1; DESIGN.md's table).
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
  x0: [0.0, 0.0, 0.0, 0.0]
  box_low: [-20.0, -10.0, -3.141592653589793, -10.0]
  box_high: [20.0, 10.0, 3.141592653589793, 10.0]
  grid_dims: [ydot, theta, thetadot]
  grid_bins: [10, 20, 10]
  invariant_features: [y]

n_iter: 4
rollout_length: 41

evaluation:
  n_onestep: 1250
  horizon: 10
  n_trajectories: 6
  trajectory_length: 60
  starts_per_trajectory: 10
  seed: 2022
  mape_eps: 1.0e-6

# Table 1: every method executes rollout_length actions per iteration.
horizons:
  sepa: {M: 40}
  info: {T: 41}
  glob: {M: 30, T: 10}
  iglob: {M: 31, T: 10}
