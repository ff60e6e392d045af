# The benchmark of active model learning: `python -m glx.study bench` runs every task ×
# method × seed of this suite (resumable) and writes the leaderboard (docs/benchmark.md).
# Change any entry on the command line, e.g. `--set seeds=5 tasks.pendulum.seeds=3`, or
# run a subset: `--tasks pendulum acrobot --methods random sepa greedy`.
#
# methods: conf/method/ options; `<method>+<setting>` runs the method with one of the
#   study's settings (glx.study.runs.SETTINGS: closed = closed-loop execution, delta,
#   drop), its runs in runs_<setting>/ beside the task's runs/.
# tasks: <name>: the glx overrides that make the task (system, its settings, n_iter,
#   rollout_length, model), its seeds (default: `seeds`) and why it is in the suite.
#   A task's runs live in <results>/<name>/runs[_<setting>]/<method>_seed<k>/: the three
#   paper systems share theirs with the study (python -m glx.study run).
seeds: 10
methods: [random, sepa, info, glob, iglob, reach, mi, greedy, rhc, opax, imspe,
          sepa+closed, glob+closed, iglob+closed, reach+closed]
tasks:
  cartpole:
    why: >-
      the paper's cart-pole (4-D state, y invariant); 29 % of its box reachable within
      an iteration, so exploring means swinging the pole up
    overrides: [system=cartpole]
    seeds: 20
  reacher2:
    why: >-
      the paper's modified Reacher-v2 (MuJoCo, 2 links, 4-D); most of its evaluation
      box lies beyond the arm's terminal speed, the case for the reachable-state measure
    overrides: [system=reacher2]
    seeds: 20
  reacher3:
    why: >-
      the paper's 3-link reacher (6-D), where the methods differ most
    overrides: [system=reacher3]
    seeds: 20
  pendulum:
    why: >-
      dm_control pendulum/swingup, the smallest nonlinear task (3-D GP state: the
      angle's sine and cosine and its speed); too little torque to lift the pole at
      once, so a method must pump energy to leave the bottom
    overrides: [system=dmc, system.task=pendulum/swingup]
  point_mass:
    why: >-
      dm_control point_mass/easy, near-linear dynamics (4-D): a control where random
      actions already learn well, so a method that plans wastes nothing only if it ties
    overrides: [system=dmc, system.task=point_mass/easy]
  cartpole_swingup:
    why: >-
      dm_control cartpole/swingup (5-D with the pole's sine and cosine), another
      cart-pole from rest at the bottom, its physics and limits the suite's own
    overrides: [system=dmc, system.task=cartpole/swingup]
  acrobot:
    why: >-
      dm_control acrobot/swingup, underactuated and chaotic (6-D, one motor at the
      elbow), where open-loop plans on a wrong model go astray fastest
    overrides: [system=dmc, system.task=acrobot/swingup]
  reacher_easy:
    why: >-
      dm_control reacher/easy, a planar two-link arm without gravity (6-D), the
      suite's counterpart of the paper's reachers
    overrides: [system=dmc, system.task=reacher/easy]
  finger:
    why: >-
      dm_control finger/spin, contact (9-D: a two-joint finger flicking a free hinge),
      where the dynamics are discontinuous and a smooth GP is at its weakest
    overrides: [system=dmc, system.task=finger/spin]
