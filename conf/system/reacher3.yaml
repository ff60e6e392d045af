# @package _global_
# The 3-link reacher (§IV.A.3): a plain MJCF system on glx's reacher3 asset.
system_name: reacher3   # names the system in logs, TensorBoard and reports
system:
  _target_: glx.systems.MjcfSystem
  xml_path: reacher3
  frame_skip: 1
  velocity_limit: 10.0                 # θ̇ in [-10, 10]^3
  grid_bins: [20, 20, 20, 10, 10, 10]  # (θ1..3, θ̇1..3)

n_iter: 7
rollout_length: 61   # samples per iteration (Table 1): every method's horizons follow from it

evaluation:   # paper §IV.B; the rest as in config.yaml
  n_onestep: 5000
  longterm_steps: 20
  n_trajectories: 8
  trajectory_length: 100
