"""The modified Reacher-v2 (§IV.A.2): a MuJoCo arm whose state holds fingertip velocities.

The 3-link reacher (§IV.A.3) needs nothing beyond ``MjcfSystem`` and its asset
(``conf/system/reacher3.yaml``)."""

from __future__ import annotations

import logging
import math
from collections.abc import Sequence

import mujoco
import numpy as np
import torch
from torch import Tensor

from glx.systems.checks import finite_number
from glx.systems.joints import MujocoSystem
from glx.systems.physics import MujocoSim
from glx.types import DTYPE

_PI = math.pi
log = logging.getLogger(__name__)


class Reacher2(MujocoSystem):
    """The modified Reacher-v2: state ``[cos θ1, cos θ2, sin θ1, sin θ2, vx, vy]``.

    ``(vx, vy)`` is the fingertip's linear velocity ``J(θ) θ̇`` (``J`` from
    ``mj_jacSite``). Decoding a state to joint velocities solves ``J θ̇ = v``; ``J``
    is singular where the arm is stretched or folded (``θ2 = 0, ±π``, x0 among
    them), and there the minimum-norm (least-squares) solution is used, so no NaN
    arises but the joint velocity along the singular direction is lost. glx
    therefore never decodes mid-trajectory (``rollout`` keeps the joint state).
    Box coordinates ``(θ1, θ2, vx, vy)``.

    One-step evaluation states (``sample_states``) are uniform in the paper's box
    ``(θ1, θ2, vx, vy)``, with ``θ̇ = J(θ)⁻¹ v``. Near the singular set that
    ``θ̇`` grows without bound, so a draw whose joint speed would exceed
    ``joint_speed_cap`` (default 1000 rad/s, 25 times the arm's terminal speed
    ``gear * ctrl / damping = 40`` rad/s) is redrawn: about 7 % of draws, all
    within a thin band around ``sin θ2 = 0`` (``redrawn_fraction`` holds the
    last call's share). The kept states still cover the box: half of them have
    ``|vx| > 7.5``. Most of the box lies beyond what the arm reaches from rest
    (its fingertip is no faster than about 13 m/s at 40 rad/s), as in the paper.
    The long-term test trajectories start where the arm can be instead
    (``trajectory_starts``): θ uniform in the box, θ̇ uniform in
    ``±start_speed`` (default 40 rad/s, the terminal speed); a trajectory from
    1000 rad/s would test the transient of the damping, not the learnt model.

    Args:
        xml_path: the arm's MJCF (default: glx's ``reacher2`` asset); two hinges.
        fingertip: the site whose velocity is ``(vx, vy)``.
        speed_limit: the box's ``vx, vy`` half-width.
        joint_speed_cap: the largest joint speed of a one-step state (see above).
        start_speed: the joint-speed range of the test trajectories' starts.
    """

    def __init__(self, *, xml_path: str = "reacher2", frame_skip: int = 1,
                 fingertip: str = "fingertip", speed_limit: float = 15.0,
                 joint_speed_cap: float = 1000.0, start_speed: float = 40.0,
                 box_low: Sequence[float] | None = None,
                 box_high: Sequence[float] | None = None,
                 grid_dims: Sequence[str] = ("joint0", "joint1", "vx", "vy"),
                 grid_bins: Sequence[int] = (20, 20, 10, 10),
                 invariant_features: Sequence[str] = ()) -> None:
        speed_limit = finite_number("system.speed_limit", speed_limit, positive=True)
        self.joint_speed_cap = finite_number("system.joint_speed_cap", joint_speed_cap,
                                             positive=True)
        self.start_speed = finite_number("system.start_speed", start_speed, positive=True)
        self.sim = sim = MujocoSim.from_xml(xml_path, frame_skip)
        self.xml_path = sim.xml_path
        names = sim.joint_names
        if len(names) != 2 or not sim.hinge.all():
            raise ValueError(f"{sim.source}: Reacher2 needs exactly two hinge joints, got "
                             f"{list(names)}")
        self.site = mujoco.mj_name2id(sim.model, mujoco.mjtObj.mjOBJ_SITE, fingertip)
        if self.site < 0:
            raise ValueError(f"{sim.source}: no site named {fingertip!r} (system.fingertip)")
        self.redrawn_fraction = 0.0
        self.state_names = (f"cos_{names[0]}", f"cos_{names[1]}", f"sin_{names[0]}",
                            f"sin_{names[1]}", "vx", "vy")
        self.feature_names = self.state_names
        self.feature_units = ("", "", "", "", "m/s", "m/s")
        self.box_names = (*names, "vx", "vy")
        x0 = self.encode(sim.model.qpos0[None].astype(np.float64), np.zeros((1, 2)))[0]
        super().__init__(
            u_min=sim.ctrl_range[:, 0], u_max=sim.ctrl_range[:, 1], dt=sim.dt, x0=x0,
            box_low=box_low or [-_PI, -_PI, -speed_limit, -speed_limit],
            box_high=box_high or [_PI, _PI, speed_limit, speed_limit],
            grid_dims=grid_dims, grid_bins=grid_bins, invariant_features=invariant_features)

    def jacobian(self, qpos: np.ndarray) -> np.ndarray:
        """Planar fingertip Jacobians ``d(x, y)/d(θ1, θ2)``, `B x 2 x 2`."""
        m, d = self.sim.model, self.sim.data
        jac = np.empty((len(qpos), 2, m.nv))
        jacp = np.zeros((3, m.nv))
        for b in range(len(qpos)):
            d.qpos[:] = qpos[b]
            mujoco.mj_kinematics(m, d)
            mujoco.mj_comPos(m, d)
            mujoco.mj_jacSite(m, d, jacp, None, self.site)
            jac[b] = jacp[:2]
        return jac

    def encode(self, qpos: np.ndarray, qvel: np.ndarray) -> Tensor:
        v = np.einsum("bij,bj->bi", self.jacobian(qpos), qvel)
        x = np.concatenate([np.cos(qpos), np.sin(qpos), v], axis=1)
        return torch.from_numpy(x)

    def decode(self, x: Tensor) -> tuple[np.ndarray, np.ndarray]:
        x = x.detach().numpy()
        qpos = np.arctan2(x[:, 2:4], x[:, 0:2])
        jac = self.jacobian(qpos)
        qvel = np.stack([np.linalg.lstsq(j, v, rcond=1e-10)[0]
                         for j, v in zip(jac, x[:, 4:6], strict=True)])
        return qpos, qvel

    def to_box(self, x: Tensor) -> Tensor:
        return torch.cat([torch.atan2(x[..., 2:4], x[..., 0:2]), x[..., 4:6]], dim=-1)

    def from_box(self, q: Tensor) -> Tensor:
        return torch.cat([torch.cos(q[..., :2]), torch.sin(q[..., :2]), q[..., 2:]], dim=-1)

    def sample_states(self, n: int, generator: torch.Generator) -> Tensor:
        """``n`` states uniform in the box, ``θ̇`` solved from ``J(θ) θ̇ = v`` (see class)."""
        lo, hi = self.box_low.numpy(), self.box_high.numpy()
        kept_q, kept_v, count, drawn = [], [], 0, 0
        while count < n:
            r = torch.rand(2 * n, 4, generator=generator, dtype=DTYPE).numpy()
            q = lo + (hi - lo) * r
            jac = self.jacobian(q[:, :2])
            det = jac[:, 0, 0] * jac[:, 1, 1] - jac[:, 0, 1] * jac[:, 1, 0]
            adj = np.stack([np.stack([jac[:, 1, 1], -jac[:, 0, 1]], -1),
                            np.stack([-jac[:, 1, 0], jac[:, 0, 0]], -1)], 1)
            with np.errstate(divide="ignore", invalid="ignore"):
                qvel = np.einsum("bij,bj->bi", adj, q[:, 2:]) / det[:, None]
            ok = np.isfinite(qvel).all(1) & (np.abs(qvel).max(1, initial=0) <= self.joint_speed_cap)
            kept_q.append(q[ok, :2])
            kept_v.append(qvel[ok])
            count += int(ok.sum())
            drawn += len(q)
        self.redrawn_fraction = 1 - count / drawn
        log.info("Reacher2: %d states uniform in the box; %.1f%% of draws redrawn "
                 "(|θ̇| > %g rad/s near the singular set)", n, 100 * self.redrawn_fraction,
                 self.joint_speed_cap)
        return self.encode(np.concatenate(kept_q)[:n], np.concatenate(kept_v)[:n])

    def trajectory_starts(self, n: int, generator: torch.Generator) -> Tensor:
        """θ uniform in the box, θ̇ uniform in ``±start_speed`` (see class)."""
        lo, hi = self.box_low.numpy()[:2], self.box_high.numpy()[:2]
        r = torch.rand(n, 4, generator=generator, dtype=DTYPE).numpy()
        qpos = lo + (hi - lo) * r[:, :2]
        return self.encode(qpos, self.start_speed * (2 * r[:, 2:] - 1))
