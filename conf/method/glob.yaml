# Global and local explorations (Algorithm 1): eqs. 12, 14, 15, 16.
_target_: glx.methods.Glob
planner: ${planner}   # the planner= group
# Table 1's horizons for 41 samples per iteration (cart-pole); other systems:
# conf/horizons/glob_<system>.yaml
M: 30
T: 10
Q: 1.0
R: 0.01
Q_T: 10.0
