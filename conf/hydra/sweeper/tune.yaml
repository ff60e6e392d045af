# @package hydra.sweeper
# Tune settings with Optuna (hydra-optuna-sweeper): python -m glx returns the final
# record's `objective` (default the one-step score, lower is better), which the study
# minimises. Here: the planner's restarts; give your own with
#   hydra.sweeper.params='{method.T: "range(5, 20)"}'   (and a method.M that adds up)
#   python -m glx -m hydra/sweeper=tune hydra.sweeper.n_trials=20 method=iglob
defaults:
  - optuna
direction: minimize
study_name: glx
n_trials: 20
n_jobs: 1
sampler:
  seed: 0
params:
  planner.restarts: choice(2, 4, 8, 16)
  planner.lm_restarts: choice(2, 4, 8, 16)
