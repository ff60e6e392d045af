# @package method
# reach on the 3-link reacher: iGlob's horizons of Table 1 (61 samples per iteration)
M: 51
T: 10
