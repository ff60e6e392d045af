# Separated search and control: eq. 10, then steer M steps (eq. 14 form), then u*.
_target_: glx.methods.Sepa
planner: ${planner}   # the planner= group
rollout_length: ${rollout_length}   # actions per iteration, the system's (Table 1)
M: null   # steering steps: M = rollout_length - 1 (Table 1: 40 on the cart-pole, 60 on the reachers)
Q: 1.0
R: 0.01
Q_T: 10.0
noise_floor: 0.0      # planning noise floor eps: (eps x the output's training spread)^2 (0: the fit's)
