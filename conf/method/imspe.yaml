# IMSPE (the field's): the rollout that most reduces the predictive variance summed over
# a reference set uniform in the box, outputs weighed by 1 / their training spread squared
# (glx.methods.Imspe).
_target_: glx.methods.Imspe
planner: ${planner}   # the planner= group
rollout_length: ${rollout_length}   # actions per iteration, the system's (Table 1)
T: null               # the horizon: T = rollout_length
n_reference: 256      # R: reference points, uniform in the box x action bounds
reference_seed: ${seed}   # drawn per run seed (never the evaluation's seed)
redraw: false         # true: a new reference set at every iteration
noise_floor: 0.0      # planning noise floor eps: (eps x the output's training spread)^2 (0: the fit's)
