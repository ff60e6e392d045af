# MI (beyond the paper): the mutual information between a rollout's observations and
# the GP at a fixed reference set uniform in the evaluation box (glx.methods.MutualInformation).
_target_: glx.methods.MutualInformation
planner: ${planner}   # the planner= group
rollout_length: ${rollout_length}   # actions per iteration, the system's (Table 1)
# Horizons: M steps before the scored segment, then T scored, M + T = rollout_length.
# Unset (null), M = 0 and T = rollout_length (Info's form); set either and the other follows.
M: null
T: null
# The denser R, the nearer mi's objective is to info's objective=logdet (the rollout's joint
# information); 256 pins the 3-link reacher's GP down, not the cart-pole's
# (benchmarks/results/reference_coverage.md).
n_reference: 256      # R: reference points, uniform in the box x action bounds
reference_seed: 4242  # their seed (never the evaluation's)
noise_floor: 0.0      # planning noise floor eps: (eps x the output's training spread)^2 (0: the fit's)
