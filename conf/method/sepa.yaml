# Separated search and control: eq. 10, then steer M steps (eq. 14 form), then u*.
_target_: glx.methods.Sepa
planner: ${planner}   # the planner= group
# Table 1's horizons for 41 samples per iteration (cart-pole); other systems:
# conf/horizons/sepa_<system>.yaml
M: 40
Q: 1.0
R: 0.01
Q_T: 10.0
