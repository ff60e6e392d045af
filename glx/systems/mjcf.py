"""MJCF models as glx systems: a file (``MjcfSystem``) or a dm_control suite task
(``DmcSystem``), siblings that each build their physics and task."""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np

from glx.systems.checks import finite_vector
from glx.systems.dmc import load_task
from glx.systems.joints import JointStateSystem, JointTask
from glx.systems.physics import MujocoSim


def checked_x0_qpos(sim: MujocoSim, x0_qpos: Sequence[float]) -> np.ndarray:
    """``system.x0_qpos`` as joint positions `nq`: finite, one per joint, in range.

    A position beyond a limited joint's ``range`` is refused: MuJoCo would push the
    joint back at once, so x0 would not be a state the model can rest in.
    """
    m = sim.model
    qpos = finite_vector("system.x0_qpos", x0_qpos)
    if qpos.shape != (m.nq,):
        raise ValueError(f"system.x0_qpos needs {m.nq} entries (joints "
                         f"{list(sim.joint_names)}), got {qpos.tolist()}")
    for j, name in enumerate(sim.joint_names):
        value, (lo, hi) = qpos[m.jnt_qposadr[j]], m.jnt_range[j]
        if m.jnt_limited[j] and not lo <= value <= hi:
            unit = "rad" if sim.hinge[j] else "m"
            raise ValueError(f"system.x0_qpos[{int(m.jnt_qposadr[j])}]={value:g} {unit} is "
                             f"outside the range [{lo:g}, {hi:g}] {unit} of joint {name!r}")
    return qpos


class MjcfSystem(JointStateSystem):
    """Any MJCF model with hinge/slide joints and bounded motors as a glx system.

    The physics is the file's model (``MujocoSim.from_xml``, checked once); the
    task: x0 is the model's ``qpos0`` at rest unless ``x0_qpos`` is given, the
    action bounds are the actuators' ``ctrlrange``, ``dt`` is the timestep times
    ``frame_skip``. States, box, grid, the velocity-limit estimate and left-out
    joints are those of ``JointStateSystem``.

    Args:
        xml_path: an MJCF file, or the name of a bundled asset.
        frame_skip: MuJoCo steps per action.
        x0_qpos: x0's joint positions (finite, within each limited joint's range);
            default: the model's ``qpos0``.
        velocity_limit: the box's joint-velocity half-width, one number or a
            ``{joint: limit}`` mapping naming every joint; ``None``: estimated.
        slide_limit: the box's half-width for unlimited slide joints.
        exclude_joints: joints left out of the state, held at x0's value.
        box_low, box_high: the box over ``[qpos, qvel]``, both or neither.
        grid_dims, grid_bins: the exploration grid (default: every box coordinate,
            ``grid_bins`` cells each).
        invariant_features: GP-state dimensions the dynamics do not depend on.
    """

    def __init__(
        self,
        *,
        xml_path: str,
        frame_skip: int = 1,
        x0_qpos: Sequence[float] | None = None,
        velocity_limit: float | Mapping[str, float] | None = None,
        slide_limit: float = 1.0,
        exclude_joints: Sequence[str] = (),
        box_low: Sequence[float] | None = None,
        box_high: Sequence[float] | None = None,
        grid_dims: Sequence[str] | None = None,
        grid_bins: int | Sequence[int] = 10,
        invariant_features: Sequence[str] = (),
    ) -> None:
        sim = MujocoSim.from_xml(xml_path, frame_skip)
        self.xml_path = sim.xml_path
        qpos0 = sim.model.qpos0 if x0_qpos is None else checked_x0_qpos(sim, x0_qpos)
        task = JointTask(qpos0=qpos0, qvel0=np.zeros(sim.model.nv), u_min=sim.ctrl_range[:, 0],
                         u_max=sim.ctrl_range[:, 1], velocity_limit=velocity_limit,
                         slide_limit=slide_limit, exclude_joints=exclude_joints,
                         box_low=box_low, box_high=box_high, grid_dims=grid_dims,
                         grid_bins=grid_bins, invariant_features=invariant_features)
        super().__init__(sim, task)


class DmcSystem(JointStateSystem):
    """A dm_control suite task, named ``domain/task``, as a glx system.

    The physics is the task's own (its MuJoCo model, checked once by
    ``MujocoSim``, stepped ``control_timestep / timestep`` times per action); the
    task: its action bounds (``action_spec``) and its initial state: ``x0`` is the
    state the task's ``initialize_episode`` sets after ``suite.load(domain, task,
    task_kwargs={"random": seed})`` and one reset, so it is fixed by
    ``system.seed`` (joint velocities included). States, box, grid,
    velocity-limit estimate and left-out joints are those of ``JointStateSystem``.
    Tasks with free or ball joints or actuators with internal state are refused,
    naming the task and the reason.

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
        frame_skip = int(round(env.control_timestep() / model.opt.timestep))
        sim = MujocoSim(model, frame_skip, source=f"dm_control task {task}")
        spec = env.action_spec()
        super().__init__(sim, JointTask(
            qpos0=np.array(physics.data.qpos), qvel0=np.array(physics.data.qvel),
            u_min=np.broadcast_to(spec.minimum, spec.shape),
            u_max=np.broadcast_to(spec.maximum, spec.shape), velocity_limit=velocity_limit,
            slide_limit=slide_limit, exclude_joints=exclude_joints, box_low=box_low,
            box_high=box_high, grid_dims=grid_dims, grid_bins=grid_bins,
            invariant_features=invariant_features))
