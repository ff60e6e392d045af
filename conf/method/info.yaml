# Informative control trajectory: eq. 11 from x0 over T steps.
_target_: glx.methods.Info
planner: ${planner}   # the planner= group
rollout_length: ${rollout_length}   # actions per iteration, the system's (Table 1)
T: null   # the horizon: T = rollout_length (Table 1: 41 on the cart-pole, 61 on the reachers)
objective: entropy_sum   # entropy_sum (eq. 11, the paper) | logdet (the joint information)
noise_floor: 0.0      # planning noise floor eps: (eps x the output's training spread)^2 (0: the fit's)
