"""dm_control suite tasks as glx systems: ``system=dmc system.task=domain/task``."""

from __future__ import annotations

import logging
import os
from collections.abc import Mapping, Sequence

import numpy as np

from glx.errors import UsageError
from glx.systems.mjcf import MjcfSystem, MujocoSim, unsupported_reason

os.environ.setdefault("MUJOCO_GL", "disable")


def _suite():
    # dm_control logs its rendering set-up at INFO through absl; glx never renders
    logging.getLogger("absl").setLevel(logging.WARNING)
    from dm_control import suite  # imported on use: dm_control is slow to import

    return suite


def supported_tasks() -> list[str]:
    """``domain/task`` of every suite task glx can explore (hinge and slide joints only,
    bounded actuators without internal state)."""
    suite = _suite()
    out = []
    for domain, task in suite.ALL_TASKS:
        env = suite.load(domain, task, task_kwargs={"random": 0})
        if unsupported_reason(env.physics.model.ptr) is None:
            out.append(f"{domain}/{task}")
    return out


def load_task(task: str, seed: int):
    """The suite environment of ``domain/task``, reset under ``seed``."""
    suite = _suite()
    domain, _, name = task.partition("/")
    names = {f"{d}/{t}" for d, t in suite.ALL_TASKS}
    if task not in names:
        raise UsageError(f"system.task={task!r} is not a dm_control suite task; give "
                         "domain/task, e.g. cartpole/swingup (system.task=list prints "
                         "the tasks glx can run)")
    env = suite.load(domain, name, task_kwargs={"random": int(seed)})
    env.reset()  # the task's initialize_episode under the seed: glx's x0
    return env


class DmcSystem(MjcfSystem):
    """A dm_control suite task, named ``domain/task``, as a glx system.

    The task's own physics and MJCF, its control timestep (MuJoCo steps per action:
    ``control_timestep / timestep``), its action bounds (``action_spec``), and its
    initial state: ``x0`` is the state the task's ``initialize_episode`` sets after
    ``suite.load(domain, task, task_kwargs={"random": seed})`` and one reset, so it
    is fixed by ``system.seed`` (joint velocities included). States, box, grid,
    velocity-limit estimate and left-out joints are those of ``MjcfSystem`` on the
    task's model. Tasks with free or ball joints
    or actuators with internal state are refused, naming the task and the reason.

    Args:
        task: ``domain/task``, e.g. ``cartpole/swingup``.
        seed: the task's random seed for the initial state.
        Others as ``MjcfSystem``.
    """

    def __init__(self, *, task: str, seed: int = 0,
                 velocity_limit: float | Mapping[str, float] | None = None,
                 slide_limit: float = 1.0, exclude_joints: Sequence[str] = (),
                 box_low: Sequence[float] | None = None,
                 box_high: Sequence[float] | None = None,
                 grid_dims: Sequence[str] | None = None, grid_bins: int | Sequence[int] = 10,
                 invariant_features: Sequence[str] = ()) -> None:
        self.task = task
        self._env = env = load_task(task, seed)  # keeps the model's owner alive
        physics = env.physics
        model = physics.model.ptr
        reason = unsupported_reason(model)
        if reason is not None:
            raise UsageError(f"dm_control task {task}: {reason}")
        frame_skip = int(round(env.control_timestep() / model.opt.timestep))
        sim = MujocoSim(model, frame_skip, source=f"dmc:{task}")
        spec = env.action_spec()
        self._setup(sim, qpos0=np.array(physics.data.qpos), qvel0=np.array(physics.data.qvel),
                    u_min=np.broadcast_to(spec.minimum, spec.shape),
                    u_max=np.broadcast_to(spec.maximum, spec.shape),
                    velocity_limit=velocity_limit, slide_limit=slide_limit,
                    exclude_joints=exclude_joints, box_low=box_low, box_high=box_high,
                    grid_dims=grid_dims, grid_bins=grid_bins,
                    invariant_features=invariant_features)
