# @package method
# sepa on the modified Reacher-v2: Table 1 (61 samples per iteration)
M: 60
