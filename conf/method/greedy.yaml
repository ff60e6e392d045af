# Greedy (the field's): one step at a time, the action whose next prediction is most
# uncertain (variance share); re-plans every step (glx.methods.Greedy).
_target_: glx.methods.Greedy
planner: ${planner}   # the planner= group
rollout_length: ${rollout_length}   # actions per iteration, the system's (Table 1)
noise_floor: 0.0      # planning noise floor eps (no effect here: a variance share is the latent variance)
