# @package method
# sepa on the 3-link reacher: Table 1 (61 samples per iteration)
M: 60
