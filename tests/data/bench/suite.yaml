# A small benchmark for tests/test_leaderboard.py: its runs are committed in runs/
# (python -m glx.study bench --suite tests/data/bench/suite.yaml
#  --results tests/data/bench/runs --only-runs --jobs 2), two short iterations each.
seeds: 3
methods: [random, sepa, greedy, sepa+closed]
tasks:
  double_integrator:
    why: >-
      a double integrator, whose whole box is reachable
    overrides: [system=double_integrator, n_iter=2, rollout_length=12,
                evaluation.n_onestep=200, evaluation.reachable_n=100,
                evaluation.reachable_rollouts=24]
  pendulum:
    why: >-
      dm_control pendulum/swingup
    overrides: [system=dmc, system.task=pendulum/swingup, n_iter=2, rollout_length=12,
                evaluation.n_onestep=200, evaluation.reachable_n=100,
                evaluation.reachable_rollouts=24]
