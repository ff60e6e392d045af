# @package _global_
# A double integrator (glx.systems.DoubleIntegrator): a controllable toy whose GP is
# accurate and whose whole box is reachable, for checking that a method reaches what it
# aims at (not in the paper).
system_name: double_integrator   # names the system in logs, TensorBoard and reports
system:
  _target_: glx.systems.DoubleIntegrator
  u_max: 1.0
  dt: 0.1
  x0: [0.0, 0.0]
  box_low: [-2.0, -2.0]   # (p, v)
  box_high: [2.0, 2.0]
  grid_bins: [20, 20]

n_iter: 4
rollout_length: 41   # samples per iteration: every method's horizons follow from it

evaluation:   # paper §IV.B's kind; the rest as in config.yaml
  n_onestep: 500
  n_trajectories: 4
