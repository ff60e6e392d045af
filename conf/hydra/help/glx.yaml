# `python -m glx --help`: glx's own help page (Hydra's help template).
app_name: glx
header: |-
  glx: actively learning Gaussian-process models of dynamical systems.

  Each run starts from one random rollout (D_init), then for n_iter iterations fits
  an exact GP on all data, lets the method plan the next rollout through the GP,
  executes it on the true system and scores the refitted model (one-step and
  long-term RMSE/MAPE, exploration ratio, entropy sum of the explored trajectory).
footer: |-
  Outputs: one run dir per run, outputs/runs/<time>_<method>_<system>_seed<k>/
  (sweeps: outputs/multirun/<date>/<time>/<job>_...), holding config.yaml, run.json
  (what the run is, how it ended), metrics.jsonl, tb/ (TensorBoard), data.npz,
  model.pt and checkpoint.pt (glx.outputs).
  Aggregate a sweep:  python -m glx.report outputs/multirun/<date>/<time> [--out DIR]
                      (report.md, CSVs and the paper's figures per system)
  Read a run back:    glx.load_run(run_dir) -> (system, model, config)

  Powered by Hydra (https://hydra.cc); `--hydra-help` lists Hydra's own options.
template: |-
  ${hydra.help.header}

  == Config groups (choose one option each: group=option) ==
  $APP_CONFIG_GROUPS

  == Most used overrides ==
    method=sepa|info|glob|iglob|reach|mi|random|greedy|rhc|opax|imspe  exploration method (default iglob)
    execution.replan_every=10              re-plan from the observed state every 10 steps (closed loop)
    system=cartpole|reacher2|reacher3|mjcf|dmc|double_integrator  true system (default cartpole)
    system.xml_path=/path/to/model.xml     with system=mjcf: your MuJoCo model
    system.task=cartpole/swingup           with system=dmc: a dm_control suite task (list: all)
    seed=3                                 D_init, restarts and torch's seed
    n_iter=4 rollout_length=41             iterations; actions per iteration
    method.M=20                            a horizon (the other follows from rollout_length)
    model.drop_invariant=true              leave invariant dims (cart-pole y) out of the GP input
    model.target=delta                     predict x_{t+1} - x_t
    planner.restarts=8 planner.maxiter=200  L-BFGS-B planner
    resume=true hydra.run.dir=<run dir>    continue an interrupted run
    -m method=sepa,iglob seed='range(20)'  a sweep (add hydra/launcher=joblib for parallel jobs)
    -m hydra/launcher=slurm hydra.launcher.partition=<p> ...  the sweep on a Slurm cluster
    system.exclude_joints=[target_x]       with mjcf/dmc: leave joints out of the state

  == The composed config (change any value with key=value) ==
  $CONFIG
  ${hydra.help.footer}
