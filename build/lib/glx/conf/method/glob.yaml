# Global and local explorations (Algorithm 1): eqs. 12, 14, 15, 16.
_target_: glx.methods.Glob
planner: ${planner}   # the planner= group
M: ${horizons.glob.M}
T: ${horizons.glob.T}
Q: 1.0
R: 0.01
Q_T: 10.0
