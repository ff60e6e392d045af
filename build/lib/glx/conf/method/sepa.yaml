# Separated search and control: eq. 10, then steer M steps (eq. 14 form), then u*.
_target_: glx.methods.Sepa
planner: ${planner}   # the planner= group
M: ${horizons.sepa.M}
Q: 1.0
R: 0.01
Q_T: 10.0
