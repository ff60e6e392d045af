# MI (beyond the paper): the mutual information between a rollout's observations and
# the GP at a fixed reference set uniform in the evaluation box (glx.methods.MutualInformation).
_target_: glx.methods.MutualInformation
planner: ${planner}   # the planner= group
# Info's horizon of Table 1 for 41 samples per iteration; other systems:
# conf/horizons/mi_<system>.yaml
T: 41
M: 0                  # steps before the scored segment (0: the whole rollout, Info's form)
n_reference: 256      # R: reference points, uniform in the box x action bounds
reference_seed: 4242  # their seed (never the evaluation's)
