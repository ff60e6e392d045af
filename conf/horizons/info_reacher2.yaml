# @package method
# info on the modified Reacher-v2: Table 1 (61 samples per iteration)
T: 61
