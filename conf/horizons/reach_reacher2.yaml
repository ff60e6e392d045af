# @package method
# reach on the modified Reacher-v2: iGlob's horizons of Table 1 (61 samples per iteration)
M: 51
T: 10
