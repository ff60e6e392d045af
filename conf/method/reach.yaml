# Reach (beyond the paper): one (M+T)-step rollout from x0, every action free,
# maximising the information of its last T steps (glx.methods.Reach).
_target_: glx.methods.Reach
planner: ${planner}   # the planner= group
rollout_length: ${rollout_length}   # actions per iteration, the system's (Table 1)
# Horizons as iGlob's: M + T = rollout_length; unset (null), T = 10 and M the rest;
# set either and the other follows (M may be 0).
M: null
T: null
objective: logdet   # logdet (the segment's joint information; benchmarks/results/method_design.md) | entropy_sum (eqs. 16-17 on the segment)
noise_floor: 0.0      # planning noise floor eps: (eps x the output's training spread)^2 (0: the fit's)
