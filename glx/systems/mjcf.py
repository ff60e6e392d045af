"""MuJoCo systems: the simulator wrapper, the joint-state base and any MJCF model."""

from __future__ import annotations

import logging
import math
from abc import abstractmethod
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import Any

import mujoco
import numpy as np
import torch
from torch import Tensor

from glx.systems.base import System

log = logging.getLogger(__name__)
Hold = Callable[[np.ndarray, np.ndarray], tuple[np.ndarray, np.ndarray]]
ASSETS = Path(__file__).with_name("assets")
_HINGE, _SLIDE = int(mujoco.mjtJoint.mjJNT_HINGE), int(mujoco.mjtJoint.mjJNT_SLIDE)
_DIVERGED = [int(w) for w in (mujoco.mjtWarning.mjWARN_BADQPOS, mujoco.mjtWarning.mjWARN_BADQVEL,
                              mujoco.mjtWarning.mjWARN_BADQACC)]


def _per_joint(limit: float | Mapping[str, float], joints: Sequence[str],
               excluded: Sequence[str] = ()) -> list[float]:
    """A velocity limit per joint from a scalar or a ``{joint: limit}`` mapping."""
    if isinstance(limit, Mapping):
        missing = [j for j in joints if j not in limit]
        unknown = [k for k in limit if k not in joints and k not in excluded]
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


def bang_bang_reach(sim: MujocoSim, qpos0: np.ndarray, qvel0: np.ndarray,
                    u_min: np.ndarray, u_max: np.ndarray, *, rollouts: int = 16,
                    steps: int = 200, switch: tuple[float, float] = (0.005, 0.2),
                    seed: int = 0, hold: Hold | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Joint positions and velocities reached by random bang-bang rollouts from x0.

    ``rollouts`` rollouts of ``steps`` actions; each actuator sits at one of its
    bounds and flips to the other with a per-step probability that is spread
    geometrically over ``switch`` across the rollouts (bangs of 5 to 200 steps:
    long ones reach the top speeds of slow systems, short ones shake fast ones),
    from a fixed ``seed``; ``hold`` (a system's ``hold``) resets left-out joints
    between steps. Returns the reached joint states,
    `(rollouts * (steps + 1)) x nq` and `... x nv` (diverged steps left out).
    """
    rng = np.random.default_rng(seed)
    flip = np.geomspace(*switch, rollouts)[:, None]
    side = rng.integers(0, 2, size=(rollouts, sim.model.nu)).astype(bool)
    qpos = np.repeat(qpos0[None], rollouts, 0)
    qvel = np.repeat(qvel0[None], rollouts, 0)
    seen_q, seen_v = [qpos], [qvel]
    for _ in range(steps):
        side ^= rng.random(side.shape) < flip
        qpos, qvel = sim.step(qpos, qvel, np.where(side, u_max, u_min))
        if hold is not None:
            qpos, qvel = hold(qpos, qvel)
        ok = np.isfinite(qpos).all(1) & np.isfinite(qvel).all(1)
        seen_q.append(qpos[ok])
        seen_v.append(qvel[ok])
        qpos, qvel = np.where(ok[:, None], qpos, qpos0), np.where(ok[:, None], qvel, qvel0)
    return np.concatenate(seen_q), np.concatenate(seen_v)


class MjcfSystem(MujocoSystem):
    """Any MJCF model with hinge/slide joints and bounded motors as a glx system.

    State ``[cos(hinges), sin(hinges), slide positions, joint velocities]`` (joints in
    model order); the GP state is the state. Box coordinates ``[qpos, qvel]``: a
    limited joint in its ``range`` (a hinge's clipped to ``[-pi, pi]``), an unlimited
    hinge in ``[-pi, pi]``, an unlimited slide in ``+-slide_limit``, velocities in
    ``+-velocity_limit``, unless ``box_low``/``box_high`` are given. Action bounds
    come from the actuators' ``ctrlrange``; ``dt`` is the timestep times
    ``frame_skip``. ``x0`` is the model's ``qpos0`` at rest unless ``x0_qpos`` is given.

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

    Args:
        xml_path: an MJCF file, or the name of a bundled asset.
        velocity_limit: the box's joint-velocity half-width, one number or a
            ``{joint: limit}`` mapping naming every joint; ``None``: estimated.
        exclude_joints: joints left out of the state, held at x0's value.
        grid_dims, grid_bins: the exploration grid (default: every box coordinate,
            ``grid_bins`` cells each).
    """

    VELOCITY_MARGIN = 1.5
    VELOCITY_FLOOR = 0.01
    UNREACHED = 0.05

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
        self.xml_path = resolve_xml(xml_path)
        sim = MujocoSim.from_xml(xml_path, frame_skip)
        qpos0 = np.asarray(sim.model.qpos0 if x0_qpos is None else x0_qpos, dtype=np.float64)
        self._setup(sim, qpos0=qpos0, qvel0=np.zeros(sim.model.nv),
                    u_min=sim.ctrl_range[:, 0], u_max=sim.ctrl_range[:, 1],
                    velocity_limit=velocity_limit, slide_limit=slide_limit,
                    exclude_joints=exclude_joints, box_low=box_low, box_high=box_high,
                    grid_dims=grid_dims, grid_bins=grid_bins,
                    invariant_features=invariant_features)

    def _setup(self, sim: MujocoSim, *, qpos0: np.ndarray, qvel0: np.ndarray,
               u_min: np.ndarray, u_max: np.ndarray,
               velocity_limit: float | Mapping[str, float] | None, slide_limit: float,
               exclude_joints: Sequence[str],
               box_low: Sequence[float] | None, box_high: Sequence[float] | None,
               grid_dims: Sequence[str] | None, grid_bins: int | Sequence[int],
               invariant_features: Sequence[str]) -> None:
        """Names, box, grid and x0 of the model in ``sim``; then ``System.__init__``."""
        self.sim = sim
        m, all_names = sim.model, sim.joint_names
        qpos0, qvel0 = np.asarray(qpos0, dtype=np.float64), np.asarray(qvel0, dtype=np.float64)
        if qpos0.shape != (m.nq,):
            raise ValueError(f"system.x0_qpos needs {m.nq} entries, got {list(qpos0)}")
        unknown = [j for j in exclude_joints if j not in all_names]
        if unknown:
            raise ValueError(f"system.exclude_joints: no joints {unknown} in the model; its "
                             f"joints are {list(all_names)}")
        self.kept = np.array([n not in exclude_joints for n in all_names], dtype=bool)
        if not self.kept.any():
            raise ValueError(f"system.exclude_joints={list(exclude_joints)} leaves no joint "
                             "in the state")
        self._qpos0, self._qvel0 = qpos0, qvel0
        hinge = sim.hinge[self.kept]
        names = tuple(n for n, k in zip(all_names, self.kept, strict=True) if k)
        self._hinge = hinge  # of the kept joints
        self.state_names = (tuple(f"cos_{n}" for n, h in zip(names, hinge, strict=True) if h)
                            + tuple(f"sin_{n}" for n, h in zip(names, hinge, strict=True) if h)
                            + tuple(n for n, h in zip(names, hinge, strict=True) if not h)
                            + tuple(f"{n}_dot" for n in names))
        self.feature_names = self.state_names
        self.feature_units = (("",) * (2 * int(hinge.sum())) + ("m",) * int((~hinge).sum())
                              + tuple("rad/s" if h else "m/s" for h in hinge))
        self.box_names = tuple(names) + tuple(f"{n}_dot" for n in names)
        reach_q, reach_v = bang_bang_reach(sim, qpos0, qvel0, np.asarray(u_min),
                                           np.asarray(u_max), hold=self.hold)
        reach_q, reach_v = reach_q[:, self.kept], reach_v[:, self.kept]
        self.estimated: dict[str, float] | None = None
        if velocity_limit is None:
            top = np.abs(reach_v).max(0) if len(reach_v) else np.zeros(len(names))
            self.estimated = {n: max(float(f"{self.VELOCITY_MARGIN * v:.3g}"),
                                     self.VELOCITY_FLOOR) for n, v in zip(names, top, strict=True)}
            velocity_limit = self.estimated
            log.info("%s: velocity limits estimated from bang-bang rollouts: %s", sim.source,
                     self.estimated)
        if box_low is None or box_high is None:
            vel = _per_joint(velocity_limit, names, exclude_joints)
            pos_low, pos_high = [], []
            joints = np.flatnonzero(self.kept)
            for j, h in zip(joints, hinge, strict=True):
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
        x0 = self.encode(qpos0[None], qvel0[None])[0]
        super().__init__(u_min=u_min, u_max=u_max, dt=sim.dt, x0=x0, box_low=box_low,
                         box_high=box_high, grid_dims=grid_dims, grid_bins=grid_bins,
                         invariant_features=invariant_features)
        self.unreached = self._unreached(reach_q, reach_v)
        for name, share, lo, hi in self.unreached:
            log.warning("%s: bang-bang rollouts from x0 cover %.1f%% of box dimension %s "
                        "(reached [%.3g, %.3g] of [%.3g, %.3g]): most evaluation states lie "
                        "where no method may go; narrow the box (system.velocity_limit, "
                        "slide_limit, box_low/box_high)", sim.source, 100 * share, name, lo, hi,
                        float(self.box_low[self.box_names.index(name)]),
                        float(self.box_high[self.box_names.index(name)]))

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
