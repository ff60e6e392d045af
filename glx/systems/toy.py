"""A double integrator: a controllable toy whose GP is accurate, for checking that a
method reaches what it aims at."""

from __future__ import annotations

from collections.abc import Sequence

import torch
from torch import Tensor

from glx.systems.base import System
from glx.systems.checks import finite_number


class DoubleIntegrator(System):
    """A unit mass pushed by a bounded force along a line, exactly discretised.

    ``p' = p + dt v + dt^2 u / 2``, ``v' = v + dt u`` (zero-order hold), state
    ``[p, v]`` = GP state = box coordinates. Linear, so a GP of its next state is
    accurate from few points, and every state of the default box is reachable from
    rest: at full force ``|v| = 2`` after 20 steps and ``|p| = 2`` after 20 (from
    rest, ``p = 0.005 k^2``), most of the box within one 41-step iteration; the corners
    ``(p, v) = (-2, +2)`` and ``(+2, -2)`` need about 60 steps (out to ``p = -/+4`` and
    back), so two iterations. Where a method on this system fails to reach a target
    within reach, the method is at fault, not the model or the box.

    Args:
        u_max: the force bound (``|u| <= u_max``); dt: the step in seconds.
        x0, box_low, box_high, grid_bins: the start, the evaluation box ``(p, v)``
            and its exploration grid.
    """

    state_names = feature_names = box_names = ("p", "v")
    feature_units = ("m", "m/s")
    projection = ("p", "v")

    def __init__(self, *, u_max: float = 1.0, dt: float = 0.1,
                 x0: Sequence[float] = (0.0, 0.0),
                 box_low: Sequence[float] = (-2.0, -2.0),
                 box_high: Sequence[float] = (2.0, 2.0),
                 grid_bins: Sequence[int] = (20, 20)) -> None:
        u_max = finite_number("system.u_max", u_max, positive=True)
        super().__init__(u_min=[-u_max], u_max=[u_max], dt=dt, x0=x0, box_low=box_low,
                         box_high=box_high, grid_dims=self.box_names, grid_bins=grid_bins)

    def _step(self, x: Tensor, u: Tensor) -> Tensor:
        u = self.clip(u)[:, 0]
        p, v, h = x[:, 0], x[:, 1], self.dt
        return torch.stack([p + h * v + 0.5 * h * h * u, v + h * u], dim=-1)

    def features(self, x: Tensor) -> Tensor:
        return x

    def to_box(self, x: Tensor) -> Tensor:
        return x

    def from_box(self, q: Tensor) -> Tensor:
        return q
