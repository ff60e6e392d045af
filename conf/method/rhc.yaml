# RHC (the field's): receding-horizon curiosity, the whole rollout from x0 maximising the
# summed variance shares (rhc_us) or the joint information (rhc_mvr) (glx.methods.Rhc).
_target_: glx.methods.Rhc
planner: ${planner}   # the planner= group
rollout_length: ${rollout_length}   # actions per iteration, the system's (Table 1)
T: null                  # the horizon: T = rollout_length
objective: variance_sum  # variance_sum (rhc_us) | logdet (rhc_mvr)
noise_floor: 0.0      # planning noise floor eps: (eps x the output's training spread)^2 (0: the fit's; logdet only)
