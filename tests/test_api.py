"""glx from Python and the command line's conveniences: experiment, resume, sweepers."""

from __future__ import annotations

import os
import re
import subprocess
import sys
from pathlib import Path

import pytest
import torch
from conftest import SHRINK
from omegaconf import OmegaConf

import glx
from glx.outputs import RunDir

ROOT = Path(__file__).resolve().parents[1]
ENV = {**os.environ, "MUJOCO_GL": "disable", "OMP_NUM_THREADS": "1"}
# shrunk settings for the command line (iGlob's M follows: 12 - 3 = 9 steering steps)
SMALL = [*SHRINK, "method=iglob", "method.T=3"]


def _glx(*args: str, cwd: Path) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "glx", *args], cwd=cwd, env=ENV,
                          capture_output=True, text=True, timeout=300)


def test_the_readmes_python_section_runs(tmp_path, monkeypatch):
    """The README's "From Python" block, with the tests' shrunk settings added."""
    readme = (ROOT / "README.md").read_text()
    body = readme.split("## From Python", 1)[1].split("\n## ", 1)[0]
    (block,) = re.findall(r"```python\n(.*?)```", body, flags=re.S)
    real = glx.experiment
    monkeypatch.chdir(tmp_path)
    monkeypatch.setattr(glx, "experiment",
                        lambda overrides=(), run_dir=None: real([*SMALL, *overrides], run_dir))
    scope: dict = {}
    exec(block, scope)
    run = scope["run"]
    assert [r.iteration for r in run.records] == [1, 2, 3]  # resumed to n_iter=3
    assert run.run_dir.parent == Path("outputs/runs") and run.description.status == "complete"
    assert scope["mean"].shape == scope["var"].shape == (run.system.d_f,)


def test_experiment_and_resume_give_an_uninterrupted_runs_records(tmp_path):
    full = glx.experiment([*SMALL, "n_iter=3"], run_dir=tmp_path / "full")
    part = glx.experiment([*SMALL, "n_iter=2"], run_dir=tmp_path / "part")
    assert isinstance(part.model, glx.load_run(tmp_path / "part").model.__class__)
    more = glx.resume(part.run_dir, n_iter=3)
    assert [r.iteration for r in more.records] == [1, 2, 3]
    for a, b in zip(full.records, more.records, strict=True):
        assert a.onestep_rmse == b.onestep_rmse and a.onestep_score == b.onestep_score
    assert more.score == more.records[-1].onestep_score > 0
    with pytest.raises(FileNotFoundError, match="not a glx run dir"):
        glx.resume(tmp_path / "nothing")


def test_resume_by_run_dir_reads_the_runs_own_overrides(tmp_path):
    first = _glx(*SMALL, "n_iter=1", f"hydra.run.dir={tmp_path / 'run'}", cwd=tmp_path)
    assert first.returncode == 0, first.stderr[-2000:]
    more = _glx(f"resume={tmp_path / 'run'}", "n_iter=2", cwd=tmp_path)
    assert more.returncode == 0, more.stderr[-2000:]
    assert [r.iteration for r in RunDir(tmp_path / "run").records()] == [1, 2]
    saved = OmegaConf.load(tmp_path / "run" / "config.yaml")
    assert saved.n_iter == 2 and saved.method.T == 3 and saved.method.M == 9  # the first
    # launch's settings, its derived horizon written in


def test_system_step_takes_one_state(tmp_path):
    system = glx.load_run(glx.experiment([*SMALL, "n_iter=1"], tmp_path).run_dir).system
    nxt = system.step(system.x0, system.u_max)
    assert nxt.shape == (system.d_x,)
    assert torch.equal(nxt, system.step(system.x0[None], system.u_max[None])[0])


def test_the_command_line_returns_the_objective_and_optuna_tunes_a_setting(tmp_path):
    """A 2-trial Optuna sweep over the planner's restarts; the best value is the best
    trial's final one-step score."""
    swept = ("planner.restarts=", "planner.lm_restarts=")
    small = [o for o in SMALL if not o.startswith(swept)]
    proc = _glx("-m", "hydra/sweeper=tune", "hydra.sweeper.n_trials=2", *small, "n_iter=1",
                f"hydra.sweep.dir={tmp_path / 'sweep'}", cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr[-3000:]
    result = OmegaConf.load(tmp_path / "sweep" / "optimization_results.yaml")
    assert set(result.best_params) == {"planner.restarts", "planner.lm_restarts"}
    scores = [RunDir(d).records()[-1].onestep_score
              for d in (tmp_path / "sweep").iterdir() if (d / "metrics.jsonl").is_file()]
    assert len(scores) == 2 and result.best_value == pytest.approx(min(scores))


def test_run_dirs_are_named_by_system_name(tmp_path):
    proc = _glx(*SMALL, "system=dmc", "system.task=pendulum/swingup", "n_iter=1", cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr[-2000:]
    (run_dir,) = (tmp_path / "outputs" / "runs").iterdir()
    assert run_dir.name.endswith("_iglob_dmc-pendulum-swingup_seed0")
    assert not (tmp_path / "MUJOCO_LOG.TXT").exists()


def test_check_builds_without_running_and_raises_the_runs_refusals(tmp_path, monkeypatch):
    from glx.errors import UsageError

    monkeypatch.chdir(tmp_path)
    cfg = glx.check(["system=double_integrator", "method=sepa"])
    assert cfg.method._target_ == "glx.methods.Sepa"
    assert not list(tmp_path.iterdir())  # nothing written
    with pytest.raises(UsageError, match="n_iter must be a positive integer, got 0"):
        glx.check(["system=double_integrator", "n_iter=0"])
