"""The paper's cart-pole (§IV.A.1): PILCO's cart-pole with friction on the cart."""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
import torch
from torch import Tensor

from glx.systems.base import System, wrap_angle
from glx.systems.checks import finite_number, positive_int

_PI = math.pi


class CartPole(System):
    """Cart with a uniform rod pendulum; ``theta = 0`` hanging down.

    Equations of motion (a uniform rod of length ``l`` and mass ``m2``,
    centre of mass at ``l/2``, viscous friction ``b`` on the cart)::

        yddot = (2 m2 l thd^2 s + 3 m2 g s c + 4u - 4 b yd) / (4(m1+m2) - 3 m2 c^2)
        thdd  = (-3 m2 l thd^2 s c - 6(m1+m2) g s - 6(u - b yd) c)
                / (4 l (m1+m2) - 3 m2 l c^2)

    integrated over each ``dt`` with classical RK4 and ``substeps`` sub-steps, the
    action held constant (zero-order hold).

    State ``[y, ydot, theta, thetadot]``; GP state ``[y, ydot, sin, cos, thetadot]``.
    """

    state_names = ("y", "ydot", "theta", "thetadot")
    feature_names = ("y", "ydot", "sin_theta", "cos_theta", "thetadot")
    feature_units = ("m", "m/s", "", "", "rad/s")
    box_names = ("y", "ydot", "theta", "thetadot")
    feature_labels = ("y", "ẏ", "sin θ", "cos θ", "θ̇")
    projection = ("y", "theta")

    def __init__(
        self,
        *,
        m1: float = 0.5,
        m2: float = 0.5,
        l: float = 0.6,
        b: float = 0.2,
        g: float = 9.82,
        u_max: float = 3.5,
        dt: float = 0.1,
        substeps: int = 10,
        x0: Sequence[float] = (0.0, 0.0, 0.0, 0.0),
        box_low: Sequence[float] = (-20.0, -10.0, -_PI, -10.0),
        box_high: Sequence[float] = (20.0, 10.0, _PI, 10.0),
        grid_dims: Sequence[str] = ("ydot", "theta", "thetadot"),
        grid_bins: Sequence[int] = (10, 20, 10),
        invariant_features: Sequence[str] = ("y",),
    ) -> None:
        m1, m2, l = (finite_number(f"system.{k}", v, positive=True)
                     for k, v in (("m1", m1), ("m2", m2), ("l", l)))
        b, g, u_max = (finite_number(f"system.{k}", v) for k, v in (("b", b), ("g", g),
                                                                     ("u_max", u_max)))
        if b < 0:
            raise ValueError(f"system.b (the cart's friction) must be >= 0, got {b}")
        self.m1, self.m2, self.l, self.b, self.g = m1, m2, l, b, g
        self.substeps = positive_int("system.substeps", substeps)
        super().__init__(u_min=[-u_max], u_max=[u_max], dt=dt, x0=x0, box_low=box_low,
                         box_high=box_high, grid_dims=grid_dims, grid_bins=grid_bins,
                         invariant_features=invariant_features)

    def derivatives(self, x: np.ndarray, u: np.ndarray) -> np.ndarray:
        """Time derivative of the states `B x 4` under forces `B` (numpy)."""
        m1, m2, l, b, g = self.m1, self.m2, self.l, self.b, self.g
        yd, th, thd = x[:, 1], x[:, 2], x[:, 3]
        s, c = np.sin(th), np.cos(th)
        ydd = (2 * m2 * l * thd**2 * s + 3 * m2 * g * s * c + 4 * u - 4 * b * yd) / (
            4 * (m1 + m2) - 3 * m2 * c**2)
        thdd = (-3 * m2 * l * thd**2 * s * c - 6 * (m1 + m2) * g * s
                - 6 * (u - b * yd) * c) / (4 * l * (m1 + m2) - 3 * m2 * l * c**2)
        return np.stack([yd, ydd, thd, thdd], axis=-1)

    def _step(self, x: Tensor, u: Tensor) -> Tensor:
        # numpy, not torch: the rollouts step one state at a time, 40 RK4 stages per
        # step, where torch's per-op overhead made execution ~4x slower
        x = x.detach().numpy().astype(np.float64, copy=True)
        u = self.clip(u).detach().numpy()[:, 0]
        h = self.dt / self.substeps
        for _ in range(self.substeps):
            k1 = self.derivatives(x, u)
            k2 = self.derivatives(x + 0.5 * h * k1, u)
            k3 = self.derivatives(x + 0.5 * h * k2, u)
            k4 = self.derivatives(x + h * k3, u)
            x = x + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
        return torch.from_numpy(x)

    def energy(self, x: Tensor) -> Tensor:
        """Total mechanical energy (kinetic + potential), `B`."""
        m1, m2, l, g = self.m1, self.m2, self.l, self.g
        yd, th, thd = x[..., 1], x[..., 2], x[..., 3]
        kinetic = (0.5 * (m1 + m2) * yd**2 + 0.5 * m2 * l * torch.cos(th) * yd * thd
                   + m2 * l**2 * thd**2 / 6)
        return kinetic - m2 * g * 0.5 * l * torch.cos(th)

    def features(self, x: Tensor) -> Tensor:
        th = x[..., 2]
        return torch.stack([x[..., 0], x[..., 1], torch.sin(th), torch.cos(th), x[..., 3]],
                           dim=-1)

    def to_box(self, x: Tensor) -> Tensor:
        return torch.cat([x[..., :2], wrap_angle(x[..., 2:3]), x[..., 3:]], dim=-1)

    def box_of_features(self, f: Tensor) -> Tensor:
        return torch.stack([f[..., 0], f[..., 1], torch.atan2(f[..., 2], f[..., 3]), f[..., 4]],
                           dim=-1)

    def from_box(self, q: Tensor) -> Tensor:
        return q
