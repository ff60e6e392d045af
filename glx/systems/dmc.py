"""The dm_control suite: loading a task, and the tasks glx can explore.

``system=dmc system.task=domain/task`` builds a ``DmcSystem`` (``glx.systems.mjcf``)
on ``load_task``; ``system.task=list`` prints ``supported_tasks()``. This module
imports no torch, so that listing the tasks takes about a second.
"""

from __future__ import annotations

import logging
import os
import warnings
from collections.abc import Iterator
from contextlib import contextmanager
from typing import Any
from unittest import mock

import mujoco
import numpy as np

from glx.systems.physics import JOINT_TYPES, unsupported_reason

os.environ.setdefault("MUJOCO_GL", "disable")


def _suite():
    # dm_control logs its rendering set-up at INFO through absl; glx never renders
    logging.getLogger("absl").setLevel(logging.WARNING)
    from dm_control import suite  # imported on use: dm_control is slow to import

    return suite


def load_task(task: str, seed: int):
    """The suite environment of ``domain/task``, reset under ``seed``."""
    suite = _suite()
    domain, _, name = task.partition("/")
    names = {f"{d}/{t}" for d, t in suite.ALL_TASKS}
    if task not in names:
        raise ValueError(f"system.task={task!r} is not a dm_control suite task; give "
                         "domain/task, e.g. cartpole/swingup (system.task=list prints "
                         "the tasks glx can run)")
    if isinstance(seed, bool) or not isinstance(seed, int | np.integer):
        raise ValueError(f"system.seed must be an integer, got {seed!r}")
    env = suite.load(domain, name, task_kwargs={"random": int(seed)})
    env.reset()  # the task's initialize_episode under the seed: glx's x0
    return env


# ------------------------------------------------------------ system.task=list
class _Captured(Exception):
    """The MJCF (``args``: xml, assets) a suite task was about to compile."""


@contextmanager
def _xml_capture() -> Iterator[None]:
    """Make every suite task stop at its model: ``Physics.from_xml_string`` raises
    ``_Captured``. Each task function builds its physics from the MJCF its own
    arguments choose (cartpole's two poles, swimmer's links, manipulator's peg), so
    this gives every task's exact model without building its physics and task."""
    from dm_control.mujoco import Physics

    def capture(cls: type, xml_string: str, assets: dict[str, Any] | None = None) -> None:
        raise _Captured(xml_string, assets or {})

    with mock.patch.object(Physics, "from_xml_string", classmethod(capture)):
        yield


@contextmanager
def _quiet() -> Iterator[None]:
    """No warnings while models are only inspected (cheetah's deprecated settotalmass)."""
    absl = logging.getLogger("absl")
    level = absl.level
    absl.setLevel(logging.ERROR)
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            yield
    finally:
        absl.setLevel(level)


def _explorable_xml(xml: str, assets: dict[str, Any]) -> bool:
    """``unsupported_reason`` of the model of ``xml`` is ``None``, compiled cheaply.

    A free or ball joint refuses the model whatever else it holds, so such models
    are not compiled (dog's meshes take 0.9 s); the others are compiled with 1 x 1
    builtin textures (a skybox's 800 x 800 gradient took most of the 50 ms per model),
    which changes nothing ``unsupported_reason`` reads.
    """
    if not hasattr(mujoco, "MjSpec"):  # mujoco < 3.2: compile it as it is, slowly
        return unsupported_reason(mujoco.MjModel.from_xml_string(xml, assets)) is None
    spec = mujoco.MjSpec.from_string(xml, assets)
    if any(int(joint.type) not in JOINT_TYPES for joint in spec.joints):
        return False
    for texture in spec.textures:
        if texture.builtin != mujoco.mjtBuiltin.mjBUILTIN_NONE:
            texture.width = texture.height = 1
    return unsupported_reason(spec.compile()) is None


def supported_tasks() -> list[str]:
    """``domain/task`` of every suite task glx can explore (hinge and slide joints only,
    bounded actuators without internal state), in the suite's order.

    Each task's own model is checked, each distinct model once, without building
    the task's environment (see ``_xml_capture``): under 3 s and quiet, against ~10 s
    and an absl warning for ``suite.load`` of every task.
    """
    suite = _suite()
    checked: dict[tuple[str, str], bool] = {}
    out = []
    with _quiet(), _xml_capture():
        for domain, task in suite.ALL_TASKS:
            try:
                env = suite.load(domain, task, task_kwargs={"random": 0})
            except _Captured as captured:
                xml, assets = captured.args
                if (domain, xml) not in checked:
                    checked[domain, xml] = _explorable_xml(xml, assets)
                ok = checked[domain, xml]
            else:  # a task that builds its physics some other way
                ok = unsupported_reason(env.physics.model.ptr) is None
            if ok:
                out.append(f"{domain}/{task}")
    return out
