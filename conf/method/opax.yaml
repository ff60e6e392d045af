# OPAX (the field's): optimistic exploration, information along a rollout hallucinated
# within beta standard deviations of the GP mean (glx.methods.Opax).
_target_: glx.methods.Opax
planner: ${planner}   # the planner= group
rollout_length: ${rollout_length}   # actions per iteration, the system's (Table 1)
T: null     # the horizon: T = rollout_length
beta: 2.0   # the confidence set's width, in standard deviations
noise_floor: 0.0      # planning noise floor eps: (eps x the output's training spread)^2 (0: the fit's)
