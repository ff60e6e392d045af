# Improved global and local explorations (Algorithm 2): eqs. 17, 18.
_target_: glx.methods.IGlob
planner: ${planner}   # the planner= group
M: ${horizons.iglob.M}
T: ${horizons.iglob.T}
Q: 1.0
R: 0.01
Q_T: 10.0
