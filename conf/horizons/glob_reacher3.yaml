# @package method
# glob on the 3-link reacher: Table 1 (61 samples per iteration)
M: 50
T: 10
