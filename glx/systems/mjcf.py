"""Any MJCF model with hinge/slide joints and motors as a glx system (raw MuJoCo)."""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path

import mujoco
import numpy as np
import torch
from torch import Tensor

from glx.systems.base import DTYPE, System

ASSETS = Path(__file__).with_name("assets")
_HINGE, _SLIDE = int(mujoco.mjtJoint.mjJNT_HINGE), int(mujoco.mjtJoint.mjJNT_SLIDE)


def resolve_xml(xml_path: str | Path) -> Path:
    """A path to an MJCF file, or the name of one of glx's assets (``reacher3``)."""
    path = Path(xml_path).expanduser()
    if path.is_file():
        return path
    asset = ASSETS / f"{xml_path}.xml"
    if asset.is_file():
        return asset
    bundled = sorted(p.stem for p in ASSETS.glob("*.xml"))
    raise FileNotFoundError(f"system.xml_path={xml_path!r} is neither an MJCF file nor one "
                            f"of glx's assets {bundled}")


class MjcfSystem(System):
    """An MJCF model stepped by raw ``mujoco`` (faster than dm_control's ``Physics``
    for the per-sample set-state/step calls glx makes; see ``benchmarks/``).

    State ``[cos(hinges), sin(hinges), slide positions, joint velocities]`` (joints in
    model order); the GP state is the state. Box coordinates ``[qpos, qvel]``: hinge
    angles in ``[-pi, pi]``, slide positions in their ``range`` (or
    ``+-slide_limit`` if unlimited), velocities in ``+-velocity_limit``, unless
    ``box_low``/``box_high`` are given. Action bounds come from the actuators'
    ``ctrlrange``; ``dt`` is the timestep times ``frame_skip``. ``x0`` is the model's
    ``qpos0`` at rest unless ``x0_qpos`` is given.

    ``step`` sets MuJoCo to the state, applies the clipped action for ``frame_skip``
    steps and reads the next state; ``rollout`` keeps the joint state between steps
    (never decoding an observation mid-trajectory).

    Args:
        xml_path: an MJCF file, or the name of a bundled asset.
        grid_dims, grid_bins: the exploration grid (default: every box coordinate,
            ``grid_bins`` cells each).
    """

    def __init__(
        self,
        *,
        xml_path: str,
        frame_skip: int = 1,
        x0_qpos: Sequence[float] | None = None,
        velocity_limit: float = 10.0,
        slide_limit: float = 1.0,
        box_low: Sequence[float] | None = None,
        box_high: Sequence[float] | None = None,
        grid_dims: Sequence[str] | None = None,
        grid_bins: int | Sequence[int] = 10,
        invariant_features: Sequence[str] = (),
    ) -> None:
        self.xml_path = resolve_xml(xml_path)
        self.model = mujoco.MjModel.from_xml_path(str(self.xml_path))
        self.data = mujoco.MjData(self.model)
        m = self.model
        if int(frame_skip) < 1:
            raise ValueError(f"system.frame_skip must be >= 1, got {frame_skip}")
        self.frame_skip = int(frame_skip)
        names = [mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_JOINT, j) or f"joint{j}"
                 for j in range(m.njnt)]
        bad = [n for n, t in zip(names, m.jnt_type, strict=True) if int(t) not in (_HINGE, _SLIDE)]
        if bad or m.nq != m.njnt or m.nv != m.njnt:
            raise ValueError(f"{self.xml_path}: glx needs hinge and slide joints only; "
                             f"joints {bad} are free or ball joints")
        if m.nu == 0:
            raise ValueError(f"{self.xml_path}: the model has no actuators to explore with")
        if m.na > 0:
            raise ValueError(f"{self.xml_path}: actuators with internal state (dyntype "
                             "filter/integrator, na > 0) are not supported: glx's state "
                             "holds joint positions and velocities only")
        if not bool(np.all(m.actuator_ctrllimited)):
            raise ValueError(f"{self.xml_path}: every actuator needs a ctrlrange "
                             "(ctrllimited) to bound the actions")
        self.joint_names = tuple(names)
        self.hinge = np.array([int(t) == _HINGE for t in m.jnt_type])
        hinges = [n for n, h in zip(names, self.hinge, strict=True) if h]
        slides = [n for n, h in zip(names, self.hinge, strict=True) if not h]
        self.state_names = self._state_names(hinges, slides, names)
        self.feature_names = self.state_names
        self.box_names = self._box_names(names)
        if box_low is None or box_high is None:
            pos_low = [-math.pi if h else (m.jnt_range[j, 0] if m.jnt_limited[j] else
                                           -slide_limit) for j, h in enumerate(self.hinge)]
            pos_high = [math.pi if h else (m.jnt_range[j, 1] if m.jnt_limited[j] else
                                           slide_limit) for j, h in enumerate(self.hinge)]
            box_low = [*pos_low, *([-velocity_limit] * m.nv)]
            box_high = [*pos_high, *([velocity_limit] * m.nv)]
        grid_dims = tuple(grid_dims) if grid_dims is not None else self.box_names
        if isinstance(grid_bins, int):
            grid_bins = [grid_bins] * len(grid_dims)
        qpos0 = np.asarray(m.qpos0 if x0_qpos is None else x0_qpos, dtype=np.float64)
        if qpos0.shape != (m.nq,):
            raise ValueError(f"system.x0_qpos needs {m.nq} entries, got {list(qpos0)}")
        x0 = self.encode(qpos0[None], np.zeros((1, m.nv)))[0]
        ctrl = m.actuator_ctrlrange
        super().__init__(u_min=ctrl[:, 0], u_max=ctrl[:, 1], dt=m.opt.timestep * frame_skip,
                         x0=x0, box_low=box_low, box_high=box_high, grid_dims=grid_dims,
                         grid_bins=grid_bins, invariant_features=invariant_features)

    def _box_names(self, joints: list[str]) -> tuple[str, ...]:
        return tuple(joints) + tuple(f"{n}_dot" for n in joints)

    def _state_names(self, hinges: list[str], slides: list[str], joints: list[str]):
        return (tuple(f"cos_{n}" for n in hinges) + tuple(f"sin_{n}" for n in hinges)
                + tuple(slides) + tuple(f"{n}_dot" for n in joints))

    # ------------------------------------------------- joint state <-> state
    def encode(self, qpos: np.ndarray, qvel: np.ndarray) -> Tensor:
        """States from joint positions and velocities (`B x nq`, `B x nv`)."""
        h = qpos[:, self.hinge]
        x = np.concatenate([np.cos(h), np.sin(h), qpos[:, ~self.hinge], qvel], axis=1)
        return torch.from_numpy(x)

    def decode(self, x: Tensor) -> tuple[np.ndarray, np.ndarray]:
        """Joint positions and velocities of states `B x d_x`."""
        x = x.detach().numpy()
        nh, ns = int(self.hinge.sum()), int((~self.hinge).sum())
        qpos = np.empty((len(x), self.model.nq))
        qpos[:, self.hinge] = np.arctan2(x[:, nh:2 * nh], x[:, :nh])
        qpos[:, ~self.hinge] = x[:, 2 * nh:2 * nh + ns]
        return qpos, x[:, 2 * nh + ns:].copy()

    def joint_step(self, qpos: np.ndarray, qvel: np.ndarray,
                   u: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """One step (``frame_skip`` MuJoCo steps) from joint states, actions held."""
        m, d = self.model, self.data
        lo, hi = m.actuator_ctrlrange[:, 0], m.actuator_ctrlrange[:, 1]
        u = np.clip(u, lo, hi)  # MuJoCo clamps too, but keeps the raw value in d.ctrl
        qpos_next, qvel_next = np.empty_like(qpos), np.empty_like(qvel)
        for b in range(len(qpos)):
            mujoco.mj_resetData(m, d)
            d.qpos[:], d.qvel[:], d.ctrl[:] = qpos[b], qvel[b], u[b]
            for _ in range(self.frame_skip):
                mujoco.mj_step(m, d)
            qpos_next[b], qvel_next[b] = d.qpos, d.qvel
        return qpos_next, qvel_next

    # ------------------------------------------------------------- System
    def step(self, x: Tensor, u: Tensor) -> Tensor:
        qpos, qvel = self.decode(x)
        return self.encode(*self.joint_step(qpos, qvel, u.detach().numpy()))

    def rollout(self, actions: Tensor, x_start: Tensor | None = None) -> Tensor:
        single = actions.ndim == 2
        actions = actions[None] if single else actions
        x = self.x0.expand(actions.shape[0], -1) if x_start is None else x_start
        qpos, qvel = self.decode(x)
        states = [x.to(DTYPE)]
        acts = actions.detach().numpy()
        for t in range(acts.shape[1]):
            qpos, qvel = self.joint_step(qpos, qvel, acts[:, t])
            states.append(self.encode(qpos, qvel))
        out = torch.stack(states, dim=1)
        return out[0] if single else out

    def features(self, x: Tensor) -> Tensor:
        return x

    def to_box(self, x: Tensor) -> Tensor:
        nh, ns = int(self.hinge.sum()), int((~self.hinge).sum())
        qpos = torch.empty(*x.shape[:-1], self.model.nq, dtype=x.dtype)
        qpos[..., torch.from_numpy(self.hinge)] = torch.atan2(x[..., nh:2 * nh], x[..., :nh])
        qpos[..., torch.from_numpy(~self.hinge)] = x[..., 2 * nh:2 * nh + ns]
        return torch.cat([qpos, x[..., 2 * nh + ns:]], dim=-1)

    def from_box(self, q: Tensor) -> Tensor:
        nq = self.model.nq
        hinge = torch.from_numpy(self.hinge)
        h = q[..., :nq][..., hinge]
        return torch.cat([torch.cos(h), torch.sin(h), q[..., :nq][..., ~hinge], q[..., nq:]],
                         dim=-1)
