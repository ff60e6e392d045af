"""Systems over a MuJoCo physics; the joint-state system and its task.

``MujocoSystem`` is a ``System`` whose dynamics is a ``MujocoSim`` and whose state
encodes the joint state (``Reacher2``'s fingertip velocities, or the joints
themselves). As in dm_control's suite (``suite/base.py::Task`` beside
``mujoco.Physics``), the physics (``MujocoSim``) and the task (``JointTask``: x0,
action bounds, box, grid, left-out joints) are separate objects;
``JointStateSystem(sim, task)`` joins them. ``MjcfSystem`` and ``DmcSystem`` each
build their physics and task and call it.
"""

from __future__ import annotations

import logging
import math
from abc import abstractmethod
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import torch
from torch import Tensor

from glx.systems.base import System
from glx.systems.checks import finite_number
from glx.systems.physics import MujocoSim, bang_bang_reach

log = logging.getLogger(__name__)
VelocityLimit = float | Mapping[str, float] | None


class MujocoSystem(System):
    """A ``System`` whose true dynamics is a ``MujocoSim``; its state encodes joint states.

    Subclasses set ``sim`` and implement ``encode`` / ``decode`` between joint
    states and glx states, and the box coordinates. ``step`` decodes, steps and
    encodes; ``rollout`` keeps MuJoCo's joint state between steps, so a trajectory
    never depends on decoding a state mid-way. The GP state is the state.
    """

    sim: MujocoSim

    @abstractmethod
    def encode(self, qpos: np.ndarray, qvel: np.ndarray) -> Tensor:
        """States `B x d_x` from joint positions and velocities (`B x nq`, `B x nv`)."""

    @abstractmethod
    def decode(self, x: Tensor) -> tuple[np.ndarray, np.ndarray]:
        """Joint positions and velocities of states `B x d_x`."""

    def _step(self, x: Tensor, u: Tensor) -> Tensor:
        qpos, qvel = self.decode(x)
        return self.encode(*self.sim.step(qpos, qvel, u.detach().numpy()))

    def hold(self, qpos: np.ndarray, qvel: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Joint states between two steps of a rollout (default: as MuJoCo left them)."""
        return qpos, qvel

    def _rollout(self, actions: Tensor, x: Tensor) -> Tensor:
        qpos, qvel = self.decode(x)
        states = [x]
        acts = actions.detach().numpy()
        for t in range(acts.shape[1]):
            qpos, qvel = self.hold(*self.sim.step(qpos, qvel, acts[:, t]))
            states.append(self.encode(qpos, qvel))
        return torch.stack(states, dim=1)

    def features(self, x: Tensor) -> Tensor:
        return x


@dataclass(frozen=True, eq=False)  # holds arrays: compared by identity
class JointTask:
    """Where and how to explore a physics, apart from the physics itself.

    Attributes:
        qpos0, qvel0: x0's joint positions `nq` and velocities `nv`.
        u_min, u_max: action bounds, `nu` each.
        velocity_limit: the box's joint-velocity half-width, one number or a
            ``{joint: limit}`` mapping naming every kept joint; ``None``: estimated
            (see ``JointStateSystem``).
        slide_limit: the box's half-width for unlimited slide joints (> 0).
        exclude_joints: joints left out of the state, held at x0's value.
        box_low, box_high: the box over the kept joints' ``[qpos, qvel]``, both or
            neither (default: from the joints' ranges and the velocity limits).
        grid_dims, grid_bins: the exploration grid (default: every box coordinate,
            ``grid_bins`` cells each).
        invariant_features: GP-state dimensions the dynamics do not depend on.
    """

    qpos0: np.ndarray
    qvel0: np.ndarray
    u_min: np.ndarray
    u_max: np.ndarray
    velocity_limit: VelocityLimit = None
    slide_limit: float = 1.0
    exclude_joints: Sequence[str] = ()
    box_low: Sequence[float] | None = None
    box_high: Sequence[float] | None = None
    grid_dims: Sequence[str] | None = None
    grid_bins: int | Sequence[int] = 10
    invariant_features: Sequence[str] = ()

    def __post_init__(self) -> None:
        # the checks that need no model; JointStateSystem does the others
        for name in ("qpos0", "qvel0", "u_min", "u_max"):
            object.__setattr__(self, name, np.asarray(getattr(self, name), dtype=np.float64))
        object.__setattr__(self, "slide_limit",
                           finite_number("system.slide_limit", self.slide_limit, positive=True))
        object.__setattr__(self, "exclude_joints", tuple(self.exclude_joints))
        if (self.box_low is None) != (self.box_high is None):
            raise ValueError("system.box_low and system.box_high go together: give both "
                             "(lists over [qpos, qvel] of the kept joints) or neither")


def per_joint_limits(limit: float | Mapping[str, float], joints: Sequence[str],
                     excluded: Sequence[str] = ()) -> list[float]:
    """A velocity limit per joint from a number or a ``{joint: limit}`` mapping.

    Every limit must be finite and > 0; a mapping must name every joint in
    ``joints`` and nothing but them and the ``excluded`` joints.
    """
    if isinstance(limit, Mapping):
        missing = [j for j in joints if j not in limit]
        unknown = [k for k in limit if k not in joints and k not in excluded]
        if missing or unknown:
            raise ValueError(f"system.velocity_limit must give every joint {list(joints)}; "
                             f"missing {missing}, unknown {unknown}")
        return [finite_number(f"system.velocity_limit.{j}", limit[j], positive=True)
                for j in joints]
    return [finite_number("system.velocity_limit", limit, positive=True)] * len(joints)


class JointStateSystem(MujocoSystem):
    """A MuJoCo physics explored from joint states, as its task says.

    State ``[cos(hinges), sin(hinges), slide positions, joint velocities]`` (kept
    joints in model order); the GP state is the state. Box coordinates
    ``[qpos, qvel]``: a limited joint in its ``range`` (a hinge's clipped to
    ``[-pi, pi]``), an unlimited hinge in ``[-pi, pi]``, an unlimited slide in
    ``+-slide_limit``, velocities in ``+-velocity_limit``, unless the task gives
    ``box_low``/``box_high``. ``dt`` is the physics' (timestep times frame skip).

    **Velocity limits from the model.** Without ``velocity_limit`` (``None``, the
    default of ``system=mjcf`` and ``system=dmc``), each joint's limit is
    ``VELOCITY_MARGIN`` (1.5) times the largest speed it reaches in 16 random
    bang-bang rollouts of 200 steps from x0 (``bang_bang_reach``), rounded to 3
    significant digits, and at least ``VELOCITY_FLOOR``; ``estimated`` holds the
    values, which the run writes into its ``config.yaml``. Either way, a box
    coordinate that those rollouts cover less than 5 % of is logged as a
    warning: most evaluation states would lie where no method can go.

    **Left-out joints.** ``exclude_joints`` names joints (a goal marker, an
    unactuated target) that are not part of the state: each step starts them
    from x0's position and velocity, and they leave the box and the grid.

    Each setting is checked once: the physics' model by ``MujocoSim``, the task's
    own values by ``JointTask`` and the task against the model here, before the
    bang-bang rollouts; the box, grid and x0 by ``System``'s constructor after them
    (the box may come from their estimate).

    Args:
        sim: the physics.
        task: x0, action bounds, box, grid and left-out joints.
    """

    VELOCITY_MARGIN = 1.5
    VELOCITY_FLOOR = 0.01
    UNREACHED = 0.05

    def __init__(self, sim: MujocoSim, task: JointTask) -> None:
        self.sim, self._qpos0, self._qvel0 = sim, task.qpos0, task.qvel0
        self.kept = self._kept_joints(sim.joint_names, task.exclude_joints)
        names = tuple(n for n, k in zip(sim.joint_names, self.kept, strict=True) if k)
        self._hinge = sim.hinge[self.kept]  # of the kept joints
        self._set_names(names)
        velocity = (None if task.velocity_limit is None
                    else per_joint_limits(task.velocity_limit, names, task.exclude_joints))
        reach_q, reach_v = bang_bang_reach(sim, task.qpos0, task.qvel0, task.u_min,
                                           task.u_max, hold=self.hold)
        reach_q, reach_v = reach_q[:, self.kept], reach_v[:, self.kept]
        self.estimated: dict[str, float] | None = None
        if velocity is None:
            self.estimated = self._estimate(names, reach_v)
            velocity = list(self.estimated.values())
            log.info("%s: velocity limits estimated from bang-bang rollouts: %s", sim.source,
                     self.estimated)
        box_low, box_high = task.box_low, task.box_high
        if box_low is None or box_high is None:
            box_low, box_high = self._joint_box(velocity, task.slide_limit)
        grid_dims = tuple(task.grid_dims) if task.grid_dims is not None else self.box_names
        grid_bins = task.grid_bins
        if not isinstance(grid_bins, Sequence):  # one count for every grid dimension
            grid_bins = [grid_bins] * len(grid_dims)
        x0 = self.encode(task.qpos0[None], task.qvel0[None])[0]
        super().__init__(u_min=task.u_min, u_max=task.u_max, dt=sim.dt, x0=x0,
                         box_low=box_low, box_high=box_high, grid_dims=grid_dims,
                         grid_bins=grid_bins, invariant_features=task.invariant_features)
        self.unreached = self._unreached(reach_q, reach_v)
        self._warn_unreached()

    @staticmethod
    def _kept_joints(joints: Sequence[str], excluded: Sequence[str]) -> np.ndarray:
        """Which joints the state holds, `njnt` (bool)."""
        unknown = [j for j in excluded if j not in joints]
        if unknown:
            raise ValueError(f"system.exclude_joints: no joints {unknown} in the model; its "
                             f"joints are {list(joints)}")
        kept = np.array([n not in excluded for n in joints], dtype=bool)
        if not kept.any():
            raise ValueError(f"system.exclude_joints={list(excluded)} leaves no joint "
                             "in the state")
        return kept

    def _set_names(self, names: Sequence[str]) -> None:
        """State, GP-state and box names and units of the kept joints ``names``."""
        hinge = self._hinge
        self.state_names = (tuple(f"cos_{n}" for n, h in zip(names, hinge, strict=True) if h)
                            + tuple(f"sin_{n}" for n, h in zip(names, hinge, strict=True) if h)
                            + tuple(n for n, h in zip(names, hinge, strict=True) if not h)
                            + tuple(f"{n}_dot" for n in names))
        self.feature_names = self.state_names
        self.feature_units = (("",) * (2 * int(hinge.sum())) + ("m",) * int((~hinge).sum())
                              + tuple("rad/s" if h else "m/s" for h in hinge))
        self.box_names = tuple(names) + tuple(f"{n}_dot" for n in names)

    def _estimate(self, names: Sequence[str], reach_v: np.ndarray) -> dict[str, float]:
        """Velocity limits from the speeds the bang-bang rollouts reach (see class)."""
        top = np.abs(reach_v).max(0) if len(reach_v) else np.zeros(len(names))
        return {n: max(float(f"{self.VELOCITY_MARGIN * v:.3g}"), self.VELOCITY_FLOOR)
                for n, v in zip(names, top, strict=True)}

    def _joint_box(self, velocity: Sequence[float],
                   slide_limit: float) -> tuple[list[float], list[float]]:
        """The box over ``[qpos, qvel]`` from the joints' ranges and velocity limits."""
        m = self.sim.model
        pos_low, pos_high = [], []
        for j, h in zip(np.flatnonzero(self.kept), self._hinge, strict=True):
            if m.jnt_limited[j]:  # a limited hinge or slide: its range
                lo, hi = (float(v) for v in m.jnt_range[j])
                if h:
                    lo, hi = max(lo, -math.pi), min(hi, math.pi)
            else:
                lo, hi = (-math.pi, math.pi) if h else (-slide_limit, slide_limit)
            pos_low.append(lo)
            pos_high.append(hi)
        return [*pos_low, *(-v for v in velocity)], [*pos_high, *velocity]

    def _unreached(self, reach_q: np.ndarray,
                   reach_v: np.ndarray) -> list[tuple[str, float, float, float]]:
        """Box coordinates the bang-bang rollouts cover less than ``UNREACHED`` of."""
        x = self.encode_kept(reach_q, reach_v)
        q = self.to_box(x).numpy()
        lo, hi = self.box_low.numpy(), self.box_high.numpy()
        q = np.clip(q, lo, hi)
        out = []
        for i, name in enumerate(self.box_names):
            share = float((q[:, i].max() - q[:, i].min()) / (hi[i] - lo[i]))
            if share < self.UNREACHED:
                out.append((name, share, float(q[:, i].min()), float(q[:, i].max())))
        return out

    def _warn_unreached(self) -> None:
        for name, share, lo, hi in self.unreached:
            i = self.box_names.index(name)
            log.warning("%s: bang-bang rollouts from x0 cover %.1f%% of box dimension %s "
                        "(reached [%.3g, %.3g] of [%.3g, %.3g]): most evaluation states lie "
                        "where no method may go; narrow the box (system.velocity_limit, "
                        "slide_limit, box_low/box_high)", self.sim.source, 100 * share, name,
                        lo, hi, float(self.box_low[i]), float(self.box_high[i]))

    def resolved_settings(self) -> dict[str, Any]:
        """Settings the system worked out itself: the estimated velocity limits."""
        return {} if self.estimated is None else {"velocity_limit": dict(self.estimated)}

    def encode_kept(self, qpos: np.ndarray, qvel: np.ndarray) -> Tensor:
        """States from the kept joints' positions and velocities."""
        hinge = self._hinge
        h = qpos[:, hinge]
        x = np.concatenate([np.cos(h), np.sin(h), qpos[:, ~hinge], qvel], axis=1)
        return torch.from_numpy(x)

    def encode(self, qpos: np.ndarray, qvel: np.ndarray) -> Tensor:
        return self.encode_kept(qpos[:, self.kept], qvel[:, self.kept])

    def decode(self, x: Tensor) -> tuple[np.ndarray, np.ndarray]:
        """Joint states; left-out joints at x0's position and velocity."""
        hinge = self._hinge
        x = x.detach().numpy()
        nh, ns = int(hinge.sum()), int((~hinge).sum())
        kept_q = np.empty((len(x), len(hinge)))
        kept_q[:, hinge] = np.arctan2(x[:, nh:2 * nh], x[:, :nh])
        kept_q[:, ~hinge] = x[:, 2 * nh:2 * nh + ns]
        qpos = np.repeat(self._qpos0[None], len(x), 0)
        qvel = np.repeat(self._qvel0[None], len(x), 0)
        qpos[:, self.kept], qvel[:, self.kept] = kept_q, x[:, 2 * nh + ns:]
        return qpos, qvel

    def hold(self, qpos: np.ndarray, qvel: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        if self.kept.all():
            return qpos, qvel
        qpos, qvel = qpos.copy(), qvel.copy()
        qpos[:, ~self.kept], qvel[:, ~self.kept] = self._qpos0[~self.kept], self._qvel0[~self.kept]
        return qpos, qvel

    def to_box(self, x: Tensor) -> Tensor:
        hinge = self._hinge
        nh, ns = int(hinge.sum()), int((~hinge).sum())
        qpos = torch.empty(*x.shape[:-1], len(hinge), dtype=x.dtype)
        qpos[..., torch.from_numpy(hinge)] = torch.atan2(x[..., nh:2 * nh], x[..., :nh])
        qpos[..., torch.from_numpy(~hinge)] = x[..., 2 * nh:2 * nh + ns]
        return torch.cat([qpos, x[..., 2 * nh + ns:]], dim=-1)

    def from_box(self, q: Tensor) -> Tensor:
        n = len(self._hinge)
        hinge = torch.from_numpy(self._hinge)
        h = q[..., :n][..., hinge]
        return torch.cat([torch.cos(h), torch.sin(h), q[..., :n][..., ~hinge], q[..., n:]],
                         dim=-1)
