# @package _global_
# The modified Reacher-v2 (§IV.A.2): ctrlrange ±0.2, dt 0.01 s, one MuJoCo step per action.
system_name: reacher2   # names the system in logs, TensorBoard and reports
system:
  _target_: glx.systems.Reacher2
  xml_path: reacher2
  frame_skip: 1
  speed_limit: 15.0            # vx, vy in [-15, 15]
  joint_speed_cap: 1000.0      # one-step states: redraw where |θ̇| would exceed it (see Reacher2)
  start_speed: 40.0            # test trajectories start with |θ̇| <= 40 rad/s (terminal speed)
  grid_bins: [20, 20, 10, 10]  # (θ1, θ2, vx, vy)

n_iter: 6
rollout_length: 61   # samples per iteration (Table 1): every method's horizons follow from it

evaluation:   # paper §IV.B; the rest as in config.yaml
  longterm_steps: 20
  trajectory_length: 100
