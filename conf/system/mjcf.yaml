# @package _global_
# Your own MJCF model (hinge/slide joints, motors with ctrlrange):
#   python -m glx system=mjcf system.xml_path=/path/to/model.xml method=iglob
# State [cos, sin of hinge angles; slide positions; joint velocities]; bounds from
# ctrlrange; dt = timestep * frame_skip. Set the box, grid and
# rollout_length to your model (the method's horizons follow).
system_name: ${glx_stem:${system.xml_path}}   # the MJCF file's stem
system:
  _target_: glx.systems.MjcfSystem
  xml_path: ???
  frame_skip: 1
  x0_qpos: null          # default: the model's qpos0, at rest
  velocity_limit: null   # box for joint velocities: one number, {joint: limit}, or
                         # null: 1.5 x the speeds bang-bang rollouts from x0 reach
  exclude_joints: []     # joints left out of the state, held at x0's value (goal markers)
  slide_limit: 1.0       # box for unlimited slide joints
  box_low: null          # or a list over [qpos, qvel]
  box_high: null
  grid_dims: null        # default: every box coordinate
  grid_bins: 10

n_iter: 5
rollout_length: 41   # samples per iteration (Table 1): every method's horizons follow from it

evaluation:   # paper §IV.B; the rest as in config.yaml
  n_onestep: 1000
  n_trajectories: 4
