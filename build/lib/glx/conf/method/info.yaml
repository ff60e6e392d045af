# Informative control trajectory: eq. 11 from x0 over T steps.
_target_: glx.methods.Info
planner: ${planner}   # the planner= group
T: ${horizons.info.T}
