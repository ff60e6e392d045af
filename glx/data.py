"""A run's arrays: every transition (``data.npz``) and where each iteration went
(``paths.npz``).

``Transitions`` holds every ``(x_t, u_t, x_{t+1})`` with its iteration, written by the
loop after every rollout and read back by anything that inspects a run
(``Transitions.load``); ``Paths`` holds the executed, predicted and planned paths the
report's trajectory figure draws.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import torch
from torch import Tensor

from glx.io import atomic_write
from glx.types import DTYPE

FIELDS = ("x", "u", "x_next", "iteration")
log = logging.getLogger(__name__)


class Transitions:
    """All transitions collected so far, in system coordinates.

    Attributes:
        x, x_next: states before and after each transition, `N x d_x`.
        u: actions, `N x d_u`.
        iteration: the iteration that collected each transition, `N`
            (0 = the random initial data D_init).
    """

    def __init__(self, d_x: int, d_u: int) -> None:
        self.x = torch.empty(0, d_x, dtype=DTYPE)
        self.u = torch.empty(0, d_u, dtype=DTYPE)
        self.x_next = torch.empty(0, d_x, dtype=DTYPE)
        self.iteration = torch.empty(0, dtype=torch.long)

    def __len__(self) -> int:
        return len(self.u)

    def append(self, states: Tensor, actions: Tensor, iteration: int) -> None:
        """Add one rollout: visited states `(H+1) x d_x` and its actions `H x d_u`."""
        if len(states) != len(actions) + 1:
            raise ValueError(f"a rollout of {len(actions)} actions visits {len(actions) + 1} "
                             f"states, got {len(states)}")
        self.x = torch.cat([self.x, states[:-1]])
        self.u = torch.cat([self.u, actions])
        self.x_next = torch.cat([self.x_next, states[1:]])
        self.iteration = torch.cat(
            [self.iteration, torch.full((len(actions),), iteration, dtype=torch.long)])

    def visited(self) -> Tensor:
        """Every state visited so far: x0 and all next states, `(N+1) x d_x`."""
        # every rollout starts at x0, so the first start stands for all of them
        return torch.cat([self.x[:1], self.x_next]) if len(self) else self.x

    # ---------------------------------------------------------- persistence
    def state_dict(self) -> dict[str, Tensor]:
        return {name: getattr(self, name) for name in FIELDS}

    def load_state_dict(self, state: dict[str, Tensor]) -> None:
        for name in FIELDS:
            setattr(self, name, state[name])

    def save(self, path: str | Path) -> None:
        """Write ``data.npz`` (arrays ``x``, ``u``, ``x_next``, ``iteration``), atomically."""
        arrays = {k: v.numpy() for k, v in self.state_dict().items()}
        atomic_write(path, lambda fh: np.savez(fh, **arrays))

    @classmethod
    def load(cls, path: str | Path) -> Transitions:
        """Read a ``data.npz`` written by ``save``."""
        with np.load(path) as npz:
            state = {k: torch.from_numpy(npz[k]) for k in FIELDS}
        data = cls(state["x"].shape[1], state["u"].shape[1])
        data.load_state_dict(state)
        return data


@dataclass
class Paths:
    """Where each iteration went, in box coordinates (``paths.npz``).

    Per iteration (rows), NaN-padded to the longest rollout: ``executed`` the true
    states, ``predicted`` the planning model's mean rollout of the executed actions
    from x0, ``planned`` the method's own planned informative segment (iGlob's eq. 17
    rollout from x̄0, ...), each `n x (H+1) x d_box`; ``target`` the steered-to
    state, `n x d_box` (NaN: none); ``segment_start`` (-1: none) and ``iteration``,
    `n`. Per closed-loop re-plan (rows of their own): its ``replan_iteration``, the
    ``replan_step`` it was made at, the observed state it started from
    (``replan_start``, `d_box`) and the mean rollout of its actions from there under the
    conditioned model (``replan_planned``).
    """

    iteration: list[int] = field(default_factory=list)
    segment_start: list[int] = field(default_factory=list)
    executed: list[Any] = field(default_factory=list)
    predicted: list[Any] = field(default_factory=list)
    planned: list[Any] = field(default_factory=list)
    target: list[Any] = field(default_factory=list)
    replan_iteration: list[int] = field(default_factory=list)
    replan_step: list[int] = field(default_factory=list)
    replan_start: list[Any] = field(default_factory=list)
    replan_planned: list[Any] = field(default_factory=list)

    FIELDS = ("iteration", "segment_start", "executed", "predicted", "planned", "target")
    #: the closed-loop re-plans' rows (saved only where there are any)
    REPLAN_FIELDS = ("replan_iteration", "replan_step", "replan_start", "replan_planned")

    def add(self, iteration: int, *, executed: Tensor, predicted: Tensor,
            planned: Tensor | None = None, target: Tensor | None = None,
            segment_start: int | None = None) -> None:
        """One iteration's row, in box coordinates: the ``executed`` and ``predicted``
        paths `(H+1) x d_box`, the method's ``planned`` segment `S x d_box` and its
        ``target`` `d_box` (``None``: the method has none, stored as NaN) and where its
        informative segment starts (``None``: -1)."""
        nan = torch.full((1, executed.shape[-1]), float("nan"), dtype=DTYPE)
        self.iteration.append(int(iteration))
        self.segment_start.append(-1 if segment_start is None else int(segment_start))
        self.executed.append(executed.detach().numpy())
        self.predicted.append(predicted.detach().numpy())
        self.planned.append((nan if planned is None else planned.detach()).numpy())
        self.target.append((nan[0] if target is None else target.detach()).numpy())

    def add_replan(self, iteration: int, step: int, start: Tensor, planned: Tensor) -> None:
        """One closed-loop re-plan's row (box coordinates)."""
        self.replan_iteration.append(int(iteration))
        self.replan_step.append(int(step))
        self.replan_start.append(start.detach().numpy())
        self.replan_planned.append(planned.detach().numpy())

    def keep_before(self, iteration: int) -> Paths:
        rows = [i for i, it in enumerate(self.iteration) if it < iteration]
        replans = [i for i, it in enumerate(self.replan_iteration) if it < iteration]
        kept = {f: [getattr(self, f)[i] for i in rows] for f in self.FIELDS}
        kept.update({f: [getattr(self, f)[i] for i in replans] for f in self.REPLAN_FIELDS})
        return Paths(**kept)

    def save(self, path: Path) -> None:
        def padded(rows: list[Any]) -> Any:
            width = max(len(r) for r in rows)
            out = np.full((len(rows), width, rows[0].shape[-1]), np.nan)
            for i, r in enumerate(rows):
                out[i, :len(r)] = r
            return out

        arrays = {"iteration": np.asarray(self.iteration),
                  "segment_start": np.asarray(self.segment_start),
                  "executed": padded(self.executed), "predicted": padded(self.predicted),
                  "planned": padded(self.planned), "target": np.stack(self.target)}
        if self.replan_iteration:
            arrays.update(replan_iteration=np.asarray(self.replan_iteration),
                          replan_step=np.asarray(self.replan_step),
                          replan_start=np.stack(self.replan_start),
                          replan_planned=padded(self.replan_planned))
        atomic_write(path, lambda fh: np.savez(fh, **arrays))

    @classmethod
    def load(cls, path: Path) -> Paths:
        with np.load(path) as npz:
            return cls(**{f: list(npz[f]) for f in (*cls.FIELDS, *cls.REPLAN_FIELDS)
                          if f in npz.files})


def finite_prefix(states: Tensor, actions: Tensor) -> tuple[Tensor, Tensor, dict[str, Any]]:
    """Cut a rollout at its first non-finite state (a diverged simulator step).

    Args:
        states: visited states `(H+1) x d_x` (the start first); actions `H x d_u`.

    Returns:
        ``(states, actions, info)``: the rollout up to the last finite state, and
        ``{"steps": transitions kept, "stopped": whether the rollout was cut}``.
    """
    finite = torch.isfinite(states).all(-1)
    if bool(finite.all()):
        return states, actions, {"steps": len(actions), "stopped": False}
    first_bad = int((~finite).nonzero()[0, 0])
    log.warning("the true system's state became non-finite after %d of %d actions; the "
                "rollout stops there and keeps the %d transitions before it",
                first_bad, len(actions), max(first_bad - 1, 0))
    keep = max(first_bad - 1, 0)
    return states[:keep + 1], actions[:keep], {"steps": keep, "stopped": True}
