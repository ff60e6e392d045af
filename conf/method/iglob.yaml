# Improved global and local explorations (Algorithm 2): eqs. 17, 18.
_target_: glx.methods.IGlob
planner: ${planner}   # the planner= group
rollout_length: ${rollout_length}   # actions per iteration, the system's (Table 1)
# Horizons: M steering steps, then T local steps, M + T = rollout_length. Unset
# (null), T = 10 and M = rollout_length - T (Table 1: 31 on the cart-pole, 51 on the
# reachers); set either and the other follows.
M: null
T: null
Q: 1.0
R: 0.01
Q_T: 10.0
noise_floor: 0.0      # planning noise floor eps: (eps x the output's training spread)^2 (0: the fit's)
