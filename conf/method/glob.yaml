# Global and local explorations (Algorithm 1): eqs. 12, 14, 15, 16.
_target_: glx.methods.Glob
planner: ${planner}   # the planner= group
rollout_length: ${rollout_length}   # actions per iteration, the system's (Table 1)
# Horizons: M steering steps, u*, then T local steps, M + 1 + T = rollout_length.
# Unset (null), T = 10 and M = rollout_length - 1 - T (Table 1: 30 on the cart-pole,
# 50 on the reachers); set either and the other follows.
M: null
T: null
Q: 1.0
R: 0.01
Q_T: 10.0
noise_floor: 0.0      # planning noise floor eps: (eps x the output's training spread)^2 (0: the fit's)
