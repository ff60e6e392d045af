# Uniform random actions: the baseline (not in the paper's comparison).
_target_: glx.methods.Random
rollout_length: ${rollout_length}   # actions per iteration, the system's (Table 1)
