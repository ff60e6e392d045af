# @package _global_
# The paper's cart-pole (§IV.A.1): PILCO's cart-pole with friction on the cart.
system_name: cartpole   # names the system in logs, TensorBoard and reports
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
rollout_length: 41   # samples per iteration (Table 1): every method's horizons follow from it

# evaluation: the defaults of config.yaml are the paper's cart-pole settings
