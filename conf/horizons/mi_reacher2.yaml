# @package method
# mi on the modified Reacher-v2: Info's horizon of Table 1 (61 samples per iteration)
T: 61
