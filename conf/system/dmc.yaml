# @package _global_
# A dm_control suite task by name (hinge and slide joints only):
#   python -m glx system=dmc system.task=cartpole/swingup method=iglob
#   python -m glx system=dmc system.task=list      # the tasks glx can run
# The task's own physics, control timestep, action bounds and initial state
# (initialize_episode under system.seed). Set the box, grid and
# rollout_length to your task (the method's horizons follow).
system_name: "dmc:${system.task}"   # names the system in logs, TensorBoard and reports
system:
  _target_: glx.systems.DmcSystem
  task: ???
  seed: 0                # the task's random seed for x0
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
