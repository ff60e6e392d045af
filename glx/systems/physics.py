"""The physics of MuJoCo systems: loading a model, checking it, stepping it.

The physics half of an MJCF or dm_control system (dm_control's ``mujoco.Physics``
beside its ``Task``): ``MujocoSim`` steps a model from joint states, and
``bang_bang_reach`` asks it where bounded actions take it. mujoco and numpy only
(no torch), so that ``glx.systems.dmc.supported_tasks`` stays quick to import.
"""

from __future__ import annotations

import logging
from collections.abc import Callable
from pathlib import Path

import mujoco
import numpy as np

from glx.systems.checks import positive_int

log = logging.getLogger(__name__)
Hold = Callable[[np.ndarray, np.ndarray], tuple[np.ndarray, np.ndarray]]
ASSETS = Path(__file__).with_name("assets")
#: the joint types glx's state can hold (positions and velocities, one of each per joint)
JOINT_TYPES = (int(mujoco.mjtJoint.mjJNT_HINGE), int(mujoco.mjtJoint.mjJNT_SLIDE))
_HINGE = JOINT_TYPES[0]
_KIND = {int(mujoco.mjtJoint.mjJNT_FREE): "free", int(mujoco.mjtJoint.mjJNT_BALL): "ball"}
_DIVERGED = [int(w) for w in (mujoco.mjtWarning.mjWARN_BADQPOS, mujoco.mjtWarning.mjWARN_BADQVEL,
                              mujoco.mjtWarning.mjWARN_BADQACC)]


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


def load_model(path: Path) -> mujoco.MjModel:
    """The MuJoCo model of the MJCF file ``path``; MuJoCo's refusal as one line naming it."""
    try:
        return mujoco.MjModel.from_xml_path(str(path))
    except ValueError as err:  # MuJoCo's reason spans lines (error, element, line number)
        reason = "; ".join(line.strip() for line in str(err).splitlines() if line.strip())
        raise ValueError(f"MuJoCo cannot load {path}: {reason}") from None


def _bad_joint(m: mujoco.MjModel, j: int) -> str:
    """"body 'torso' has a free joint 'root'": a joint glx cannot hold, named by its body
    (the joint itself is often unnamed, a ``<freejoint/>``)."""
    body = mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_BODY, int(m.jnt_bodyid[j]))
    joint = mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_JOINT, j)
    kind = _KIND.get(int(m.jnt_type[j]), "unsupported")
    return (f"body {repr(body) if body else f'#{int(m.jnt_bodyid[j])} (unnamed)'} has a "
            f"{kind} joint" + (f" {joint!r}" if joint else ""))


def unsupported_reason(m: mujoco.MjModel) -> str | None:
    """Why glx cannot explore model ``m``, or ``None`` if it can.

    glx's state is joint positions and velocities, so every joint must be a hinge or
    a slide; it explores with bounded actuators, so there must be at least one, each
    with a ``ctrlrange`` and without internal state. A free or ball joint is named
    by its body (such joints are often unnamed).
    """
    bad = [_bad_joint(m, j) for j, t in enumerate(m.jnt_type) if int(t) not in JOINT_TYPES]
    if bad or m.nq != m.njnt or m.nv != m.njnt:
        return f"glx needs hinge and slide joints only; {', '.join(bad)}"
    if m.nu == 0:
        return "the model has no actuators to explore with"
    if m.na > 0:
        return ("actuators with internal state (dyntype filter/integrator, na > 0) are not "
                "supported: glx's state holds joint positions and velocities only")
    if not bool(np.all(m.actuator_ctrllimited)):
        return "every actuator needs a ctrlrange (ctrllimited) to bound the actions"
    return None


def _mujoco_warning(message: str) -> None:
    """MuJoCo's warnings into glx's log instead of a ``MUJOCO_LOG.TXT`` in the working
    directory (a diverged step is still seen through ``MjData.warning``)."""
    log.debug("MuJoCo: %s", message)


class MujocoSim:
    """A MuJoCo model stepped from joint states with the raw ``mujoco`` bindings.

    Raw bindings rather than dm_control's ``Physics``: for the per-sample
    set-state/step calls glx makes (1250 one-step evaluation states on the
    reacher) they took 2.5x less time (``docs/performance.md``).

    Checks, once, that glx can use the model (``unsupported_reason``): hinge and
    slide joints only (the state is joint positions and velocities), at least one
    actuator, every actuator with a ``ctrlrange`` and no internal state.

    Args:
        model: the MuJoCo model.
        frame_skip: MuJoCo steps per action (``dt = timestep * frame_skip``).
        source: what the model was loaded from, for messages.
        xml_path: the MJCF file it was loaded from, if any.
    """

    def __init__(self, model: mujoco.MjModel, frame_skip: int = 1, source: str = "model",
                 xml_path: Path | None = None) -> None:
        frame_skip = positive_int("system.frame_skip", frame_skip)
        mujoco.set_mju_user_warning(_mujoco_warning)
        reason = unsupported_reason(model)
        if reason is not None:
            raise ValueError(f"{source}: {reason}")
        m = model
        names = [mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_JOINT, j) or f"joint{j}"
                 for j in range(m.njnt)]
        self.model, self.data = m, mujoco.MjData(m)
        self.frame_skip, self.source, self.xml_path = frame_skip, source, xml_path
        self.joint_names = tuple(names)
        self.hinge = np.array([int(t) == _HINGE for t in m.jnt_type], dtype=bool)

    @classmethod
    def from_xml(cls, xml_path: str | Path, frame_skip: int = 1) -> MujocoSim:
        """The simulator of an MJCF file or bundled asset (see ``resolve_xml``)."""
        path = resolve_xml(xml_path)
        return cls(load_model(path), frame_skip, source=str(path), xml_path=path)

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
