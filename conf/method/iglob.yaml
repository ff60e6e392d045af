# Improved global and local explorations (Algorithm 2): eqs. 17, 18.
_target_: glx.methods.IGlob
planner: ${planner}   # the planner= group
# Table 1's horizons for 41 samples per iteration (cart-pole); other systems:
# conf/horizons/iglob_<system>.yaml
M: 31
T: 10
Q: 1.0
R: 0.01
Q_T: 10.0
