"""dm_control suite tasks as systems: the suite's own physics, one step at a time."""

from __future__ import annotations

import math
import os
import subprocess
import sys

import mujoco
import numpy as np
import pytest
import torch
from tolerances import ulps

from glx.systems import DmcSystem, dmc
from glx.systems.dmc import load_task, supported_tasks
from glx.systems.physics import unsupported_reason

TASKS = ["pendulum/swingup", "acrobot/swingup", "cartpole/swingup", "reacher/easy",
         "point_mass/easy", "finger/spin"]
#: what ``suite.load`` + ``unsupported_reason`` of every suite task gives (docs/usage.md's
#: suite table; measured with dm_control 1.0.x)
SUPPORTED = [
    "acrobot/swingup", "acrobot/swingup_sparse", "ball_in_cup/catch", "cartpole/balance",
    "cartpole/balance_sparse", "cartpole/swingup", "cartpole/swingup_sparse",
    "cartpole/two_poles", "cartpole/three_poles", "cheetah/run", "finger/spin",
    "finger/turn_easy", "finger/turn_hard", "hopper/stand", "hopper/hop",
    "manipulator/bring_ball", "manipulator/bring_peg", "manipulator/insert_ball",
    "manipulator/insert_peg", "pendulum/swingup", "point_mass/easy", "point_mass/hard",
    "reacher/easy", "reacher/hard", "stacker/stack_2", "stacker/stack_4", "swimmer/swimmer6",
    "swimmer/swimmer15", "walker/stand", "walker/walk", "walker/run"]
#: tasks whose MJCF differs from their domain's first task (poles, links, peg, boxes,
#: random bodies, terrain), and refused ones (free joints), with cheetah's deprecated
#: settotalmass warning
VARIANTS = ["cartpole/three_poles", "swimmer/swimmer15", "manipulator/bring_ball",
            "manipulator/insert_peg", "stacker/stack_4", "lqr/lqr_6_2", "quadruped/escape",
            "humanoid/run", "fish/swim", "cheetah/run", "reacher/hard"]


@pytest.mark.parametrize("task", TASKS)
def test_step_matches_the_suites_own_physics(task):
    system = DmcSystem(task=task)
    env = load_task(task, seed=0)
    physics = env.physics
    n_sub = int(round(env.control_timestep() / physics.model.opt.timestep))
    assert system.dt == pytest.approx(env.control_timestep())
    spec = env.action_spec()
    assert system.u_min.tolist() == list(np.broadcast_to(spec.minimum, spec.shape))
    # x0 is the state the task's initialize_episode set under the seed
    expected = system.encode(np.array(physics.data.qpos)[None], np.array(physics.data.qvel)[None])
    # the same encoding of the same qpos, qvel (one row vs a batch of one: a few ulps)
    torch.testing.assert_close(system.x0, expected[0], rtol=0,
                               atol=ulps(max(1.0, float(expected.abs().max())), 64))
    gen = torch.Generator().manual_seed(0)
    x = system.sample_states(3, gen)
    u = system.sample_actions(3, gen)
    ours = system.step(x, u)
    qpos, qvel = system.decode(x)
    for b in range(3):
        with physics.reset_context():
            physics.data.qpos[:] = qpos[b]
            physics.data.qvel[:] = qvel[b]
        physics.set_control(u[b].numpy())
        physics.step(n_sub)
        ref = system.encode(np.array(physics.data.qpos)[None], np.array(physics.data.qvel)[None])
        # the same MuJoCo steps through the raw bindings and through dm_control's
        # Physics (its own state handling between sub-steps): identical here; 1e-9 for
        # MuJoCo builds whose sub-steps take other vectorised paths
        torch.testing.assert_close(ours[b], ref[0], rtol=0, atol=1e-9)


@pytest.mark.parametrize("task", TASKS)
def test_iglob_runs_one_iteration_on_the_task(task, small_cfg, tmp_path):
    from glx.run import run
    from glx.runlog import flatten
    records = run(small_cfg("system=dmc", f"system.task={task}", "method=iglob", "n_iter=1"),
                  output_dir=tmp_path)
    assert len(records) == 1
    assert all(math.isfinite(v) for v in flatten(records[0].to_json()).values())


def test_unsupported_and_unknown_tasks_are_refused_by_name():
    with pytest.raises(ValueError, match="humanoid/stand: glx needs hinge and slide joints"):
        DmcSystem(task="humanoid/stand")
    with pytest.raises(ValueError, match="'cartpole/nope' is not a dm_control suite task"):
        DmcSystem(task="cartpole/nope")


def test_limited_joints_use_their_range_in_the_box():
    finger = DmcSystem(task="finger/spin")
    m = finger.sim.model
    for j, name in enumerate(finger.sim.joint_names):
        i = finger.box_names.index(name)
        if m.jnt_limited[j]:
            assert float(finger.box_low[i]) == pytest.approx(max(m.jnt_range[j, 0], -math.pi))
            assert float(finger.box_high[i]) == pytest.approx(min(m.jnt_range[j, 1], math.pi))
        else:
            assert float(finger.box_high[i]) == pytest.approx(math.pi)
    limits = {n: 3.0 + k for k, n in enumerate(finger.sim.joint_names)}
    per_joint = DmcSystem(task="finger/spin", velocity_limit=limits)
    for name, v in limits.items():
        assert float(per_joint.box_high[per_joint.box_names.index(f"{name}_dot")]) == v
    with pytest.raises(ValueError, match="must give every joint"):
        DmcSystem(task="finger/spin", velocity_limit={"hinge": 3.0})


def test_task_list_prints_the_tasks_that_work(tmp_path):
    proc = subprocess.run([sys.executable, "-m", "glx", "system=dmc", "system.task=list",
                           f"hydra.run.dir={tmp_path / 'run'}"], capture_output=True,
                          text=True, cwd=tmp_path, timeout=300,
                          env={**os.environ, "MUJOCO_GL": "disable"})
    assert proc.returncode == 0, proc.stderr[-2000:]
    tasks = proc.stdout.split()
    assert set(TASKS) <= set(tasks) and "humanoid/stand" not in tasks
    assert not (tmp_path / "run").exists()


def test_supported_tasks_builds_no_environment(monkeypatch):
    from dm_control.mujoco import Physics

    def no_physics(*args, **kwargs):
        raise AssertionError("supported_tasks built a physics")

    monkeypatch.setattr(Physics, "__init__", no_physics)
    assert supported_tasks() == SUPPORTED


def test_supported_tasks_is_quick_to_import_and_quiet(tmp_path):
    code = ("import sys; from glx.systems.dmc import supported_tasks; "
            "print(supported_tasks()); assert 'torch' not in sys.modules")
    env = {k: v for k, v in os.environ.items() if k != "MUJOCO_GL"}
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          cwd=tmp_path, timeout=120, env=env)
    assert proc.returncode == 0 and proc.stderr == "", proc.stderr[-2000:]
    assert proc.stdout == f"{SUPPORTED}\n"
    assert list(tmp_path.iterdir()) == []  # no MUJOCO_LOG.TXT


@pytest.mark.parametrize("task", VARIANTS)
def test_the_model_checked_for_a_task_is_the_one_suite_load_builds(task):
    suite = dmc._suite()
    domain, _, name = task.partition("/")
    with dmc._quiet():
        full = suite.load(domain, name, task_kwargs={"random": 0}).physics.model.ptr
        with dmc._xml_capture(), pytest.raises(dmc._Captured) as captured:
            suite.load(domain, name, task_kwargs={"random": 0})
        xml, assets = captured.value.args
        model = mujoco.MjModel.from_xml_string(xml, assets)
        cheap = dmc._explorable_xml(xml, assets)
    assert (model.nq, model.nv, model.nu, model.na) == (full.nq, full.nv, full.nu, full.na)
    for field in ("jnt_type", "jnt_bodyid", "jnt_limited", "jnt_range", "actuator_trnid",
                  "actuator_ctrllimited", "actuator_ctrlrange", "actuator_dyntype"):
        np.testing.assert_array_equal(getattr(model, field), getattr(full, field), field)
    assert cheap == (unsupported_reason(full) is None) == (task in SUPPORTED)
