# @package method
# mi on the 3-link reacher: Info's horizon of Table 1 (61 samples per iteration)
T: 61
