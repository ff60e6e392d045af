"""MuJoCo systems: the simulator wrapper, the joint-state base and any MJCF model."""

from __future__ import annotations

import math
from abc import abstractmethod
from collections.abc import Mapping, Sequence
from pathlib import Path

import mujoco
import numpy as np
import torch
from torch import Tensor

from glx.systems.base import System

ASSETS = Path(__file__).with_name("assets")
_HINGE, _SLIDE = int(mujoco.mjtJoint.mjJNT_HINGE), int(mujoco.mjtJoint.mjJNT_SLIDE)
_DIVERGED = [int(w) for w in (mujoco.mjtWarning.mjWARN_BADQPOS, mujoco.mjtWarning.mjWARN_BADQVEL,
                              mujoco.mjtWarning.mjWARN_BADQACC)]


def _per_joint(limit: float | Mapping[str, float], joints: Sequence[str]) -> list[float]:
    """A velocity limit per joint from a scalar or a ``{joint: limit}`` mapping."""
    if isinstance(limit, Mapping):
        missing = [j for j in joints if j not in limit]
        unknown = [k for k in limit if k not in joints]
        if missing or unknown:
            raise ValueError(f"system.velocity_limit must give every joint {list(joints)}; "
                             f"missing {missing}, unknown {unknown}")
        values = [float(limit[j]) for j in joints]
    else:
        values = [float(limit)] * len(joints)
    if any(v <= 0 for v in values):
        raise ValueError(f"system.velocity_limit must be > 0, got {limit}")
    return values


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


def unsupported_reason(m: mujoco.MjModel) -> str | None:
    """Why glx cannot explore model ``m``, or ``None`` if it can.

    glx's state is joint positions and velocities, so every joint must be a hinge or
    a slide; it explores with bounded actuators, so there must be at least one, each
    with a ``ctrlrange`` and without internal state.
    """
    names = [mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_JOINT, j) or f"joint{j}"
             for j in range(m.njnt)]
    bad = [n for n, t in zip(names, m.jnt_type, strict=True) if int(t) not in (_HINGE, _SLIDE)]
    if bad or m.nq != m.njnt or m.nv != m.njnt:
        return f"glx needs hinge and slide joints only; joints {bad} are free or ball joints"
    if m.nu == 0:
        return "the model has no actuators to explore with"
    if m.na > 0:
        return ("actuators with internal state (dyntype filter/integrator, na > 0) are not "
                "supported: glx's state holds joint positions and velocities only")
    if not bool(np.all(m.actuator_ctrllimited)):
        return "every actuator needs a ctrlrange (ctrllimited) to bound the actions"
    return None


class MujocoSim:
    """A MuJoCo model stepped from joint states with the raw ``mujoco`` bindings.

    Raw bindings rather than dm_control's ``Physics``: for the per-sample
    set-state/step calls glx makes (1250 one-step evaluation states on the
    reacher) they took 31 ms against 78 ms (``python benchmarks/speed.py``).

    Checks that glx can use the model: hinge and slide joints only (the state is
    joint positions and velocities), at least one actuator, every actuator with a
    ``ctrlrange`` and no internal state.

    Args:
        model: the MuJoCo model.
        frame_skip: MuJoCo steps per action (``dt = timestep * frame_skip``).
        source: what the model was loaded from, for error messages.
    """

    def __init__(self, model: mujoco.MjModel, frame_skip: int = 1, source: str = "model"):
        if int(frame_skip) < 1:
            raise ValueError(f"system.frame_skip must be >= 1, got {frame_skip}")
        reason = unsupported_reason(model)
        if reason is not None:
            raise ValueError(f"{source}: {reason}")
        m = model
        names = [mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_JOINT, j) or f"joint{j}"
                 for j in range(m.njnt)]
        self.model, self.data = m, mujoco.MjData(m)
        self.frame_skip, self.source = int(frame_skip), source
        self.joint_names = tuple(names)
        self.hinge = np.array([int(t) == _HINGE for t in m.jnt_type], dtype=bool)

    @classmethod
    def from_xml(cls, xml_path: str | Path, frame_skip: int = 1) -> MujocoSim:
        path = resolve_xml(xml_path)
        return cls(mujoco.MjModel.from_xml_path(str(path)), frame_skip, source=str(path))

    @property
    def dt(self) -> float:
        return float(self.model.opt.timestep) * self.frame_skip

    @property
    def ctrl_range(self) -> np.ndarray:
        """Action bounds, `nu x 2`."""
        return self.model.actuator_ctrlrange

    def step(self, qpos: np.ndarray, qvel: np.ndarray,
             u: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """One step (``frame_skip`` MuJoCo steps) from joint states `B x nq`, `B x nv`.

        Actions `B x nu` are clipped to ``ctrl_range`` first: MuJoCo clamps the
        control it applies but keeps the raw value in ``d.ctrl``. Where MuJoCo's
        integration diverges (it then resets the state to ``qpos0`` with a warning)
        the next state is NaN, so the loop sees the failure instead of a jump to x0.
        """
        m, d = self.model, self.data
        u = np.clip(u, self.ctrl_range[:, 0], self.ctrl_range[:, 1])
        qpos_next, qvel_next = np.empty_like(qpos), np.empty_like(qvel)
        for b in range(len(qpos)):
            mujoco.mj_resetData(m, d)
            d.qpos[:], d.qvel[:], d.ctrl[:] = qpos[b], qvel[b], u[b]
            for _ in range(self.frame_skip):
                mujoco.mj_step(m, d)
            qpos_next[b], qvel_next[b] = d.qpos, d.qvel
            if any(d.warning[w].number for w in _DIVERGED):  # diverged, and MuJoCo reset it
                qpos_next[b], qvel_next[b] = np.nan, np.nan
        return qpos_next, qvel_next


class MujocoSystem(System):
    """A ``System`` whose true dynamics is a ``MujocoSim``; its state encodes joint states.

    Subclasses implement ``encode`` / ``decode`` between joint states and glx
    states, and the box coordinates. ``step`` decodes, steps and encodes;
    ``rollout`` keeps MuJoCo's joint state between steps, so a trajectory never
    depends on decoding a state mid-way. The GP state is the state.
    """

    sim: MujocoSim

    @abstractmethod
    def encode(self, qpos: np.ndarray, qvel: np.ndarray) -> Tensor:
        """States `B x d_x` from joint positions and velocities (`B x nq`, `B x nv`)."""

    @abstractmethod
    def decode(self, x: Tensor) -> tuple[np.ndarray, np.ndarray]:
        """Joint positions and velocities of states `B x d_x`."""

    def step(self, x: Tensor, u: Tensor) -> Tensor:
        qpos, qvel = self.decode(x)
        return self.encode(*self.sim.step(qpos, qvel, u.detach().numpy()))

    def _rollout(self, actions: Tensor, x: Tensor) -> Tensor:
        qpos, qvel = self.decode(x)
        states = [x]
        acts = actions.detach().numpy()
        for t in range(acts.shape[1]):
            qpos, qvel = self.sim.step(qpos, qvel, acts[:, t])
            states.append(self.encode(qpos, qvel))
        return torch.stack(states, dim=1)

    def features(self, x: Tensor) -> Tensor:
        return x


class MjcfSystem(MujocoSystem):
    """Any MJCF model with hinge/slide joints and bounded motors as a glx system.

    State ``[cos(hinges), sin(hinges), slide positions, joint velocities]`` (joints in
    model order); the GP state is the state. Box coordinates ``[qpos, qvel]``: a
    limited joint in its ``range`` (a hinge's clipped to ``[-pi, pi]``), an unlimited
    hinge in ``[-pi, pi]``, an unlimited slide in ``+-slide_limit``, velocities in
    ``+-velocity_limit``, unless ``box_low``/``box_high`` are given. Action bounds
    come from the actuators' ``ctrlrange``; ``dt`` is the timestep times
    ``frame_skip``. ``x0`` is the model's ``qpos0`` at rest unless ``x0_qpos`` is given.

    Args:
        xml_path: an MJCF file, or the name of a bundled asset.
        velocity_limit: the box's joint-velocity half-width, one number or a
            ``{joint: limit}`` mapping naming every joint.
        grid_dims, grid_bins: the exploration grid (default: every box coordinate,
            ``grid_bins`` cells each).
    """

    def __init__(
        self,
        *,
        xml_path: str,
        frame_skip: int = 1,
        x0_qpos: Sequence[float] | None = None,
        velocity_limit: float | Mapping[str, float] = 10.0,
        slide_limit: float = 1.0,
        box_low: Sequence[float] | None = None,
        box_high: Sequence[float] | None = None,
        grid_dims: Sequence[str] | None = None,
        grid_bins: int | Sequence[int] = 10,
        invariant_features: Sequence[str] = (),
    ) -> None:
        self.xml_path = resolve_xml(xml_path)
        sim = MujocoSim.from_xml(xml_path, frame_skip)
        qpos0 = np.asarray(sim.model.qpos0 if x0_qpos is None else x0_qpos, dtype=np.float64)
        self._setup(sim, qpos0=qpos0, qvel0=np.zeros(sim.model.nv),
                    u_min=sim.ctrl_range[:, 0], u_max=sim.ctrl_range[:, 1],
                    velocity_limit=velocity_limit, slide_limit=slide_limit, box_low=box_low,
                    box_high=box_high, grid_dims=grid_dims, grid_bins=grid_bins,
                    invariant_features=invariant_features)

    def _setup(self, sim: MujocoSim, *, qpos0: np.ndarray, qvel0: np.ndarray,
               u_min: np.ndarray, u_max: np.ndarray,
               velocity_limit: float | Mapping[str, float], slide_limit: float,
               box_low: Sequence[float] | None, box_high: Sequence[float] | None,
               grid_dims: Sequence[str] | None, grid_bins: int | Sequence[int],
               invariant_features: Sequence[str]) -> None:
        """Names, box, grid and x0 of the model in ``sim``; then ``System.__init__``."""
        self.sim = sim
        m, hinge, names = sim.model, sim.hinge, sim.joint_names
        self.state_names = (tuple(f"cos_{n}" for n, h in zip(names, hinge, strict=True) if h)
                            + tuple(f"sin_{n}" for n, h in zip(names, hinge, strict=True) if h)
                            + tuple(n for n, h in zip(names, hinge, strict=True) if not h)
                            + tuple(f"{n}_dot" for n in names))
        self.feature_names = self.state_names
        self.box_names = tuple(names) + tuple(f"{n}_dot" for n in names)
        if box_low is None or box_high is None:
            vel = _per_joint(velocity_limit, names)
            pos_low, pos_high = [], []
            for j, h in enumerate(hinge):
                if m.jnt_limited[j]:  # a limited hinge or slide: its range
                    lo, hi = (float(v) for v in m.jnt_range[j])
                    if h:
                        lo, hi = max(lo, -math.pi), min(hi, math.pi)
                else:
                    lo, hi = (-math.pi, math.pi) if h else (-slide_limit, slide_limit)
                pos_low.append(lo)
                pos_high.append(hi)
            box_low = [*pos_low, *(-v for v in vel)]
            box_high = [*pos_high, *vel]
        grid_dims = tuple(grid_dims) if grid_dims is not None else self.box_names
        if isinstance(grid_bins, int):
            grid_bins = [grid_bins] * len(grid_dims)
        qpos0, qvel0 = np.asarray(qpos0, dtype=np.float64), np.asarray(qvel0, dtype=np.float64)
        if qpos0.shape != (m.nq,):
            raise ValueError(f"system.x0_qpos needs {m.nq} entries, got {list(qpos0)}")
        x0 = self.encode(qpos0[None], qvel0[None])[0]
        super().__init__(u_min=u_min, u_max=u_max, dt=sim.dt, x0=x0, box_low=box_low,
                         box_high=box_high, grid_dims=grid_dims, grid_bins=grid_bins,
                         invariant_features=invariant_features)

    def encode(self, qpos: np.ndarray, qvel: np.ndarray) -> Tensor:
        hinge = self.sim.hinge
        h = qpos[:, hinge]
        x = np.concatenate([np.cos(h), np.sin(h), qpos[:, ~hinge], qvel], axis=1)
        return torch.from_numpy(x)

    def decode(self, x: Tensor) -> tuple[np.ndarray, np.ndarray]:
        hinge = self.sim.hinge
        x = x.detach().numpy()
        nh, ns = int(hinge.sum()), int((~hinge).sum())
        qpos = np.empty((len(x), self.sim.model.nq))
        qpos[:, hinge] = np.arctan2(x[:, nh:2 * nh], x[:, :nh])
        qpos[:, ~hinge] = x[:, 2 * nh:2 * nh + ns]
        return qpos, x[:, 2 * nh + ns:].copy()

    def to_box(self, x: Tensor) -> Tensor:
        hinge = self.sim.hinge
        nh, ns = int(hinge.sum()), int((~hinge).sum())
        qpos = torch.empty(*x.shape[:-1], self.sim.model.nq, dtype=x.dtype)
        qpos[..., torch.from_numpy(hinge)] = torch.atan2(x[..., nh:2 * nh], x[..., :nh])
        qpos[..., torch.from_numpy(~hinge)] = x[..., 2 * nh:2 * nh + ns]
        return torch.cat([qpos, x[..., 2 * nh + ns:]], dim=-1)

    def from_box(self, q: Tensor) -> Tensor:
        nq = self.sim.model.nq
        hinge = torch.from_numpy(self.sim.hinge)
        h = q[..., :nq][..., hinge]
        return torch.cat([torch.cos(h), torch.sin(h), q[..., :nq][..., ~hinge], q[..., nq:]],
                         dim=-1)

