# Informative control trajectory: eq. 11 from x0 over T steps.
_target_: glx.methods.Info
planner: ${planner}   # the planner= group
# Table 1's horizons for 41 samples per iteration (cart-pole); other systems:
# conf/horizons/info_<system>.yaml
T: 41
objective: entropy_sum   # entropy_sum (eq. 11, the paper) | logdet (the joint information)
