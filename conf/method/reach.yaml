# Reach (beyond the paper): one (M+T)-step rollout from x0, every action free,
# maximising the information of its last T steps (glx.methods.Reach).
_target_: glx.methods.Reach
planner: ${planner}   # the planner= group
# iGlob's horizons of Table 1 for 41 samples per iteration; other systems:
# conf/horizons/reach_<system>.yaml
M: 31
T: 10
objective: logdet   # logdet (the segment's joint information; benchmarks/results/method_design.md) | entropy_sum (eqs. 16-17 on the segment)
