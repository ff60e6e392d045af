# @package method
# info on the 3-link reacher: Table 1 (61 samples per iteration)
T: 61
