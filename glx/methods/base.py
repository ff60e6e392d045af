"""The ``Method`` base: proposes the action sequence to execute in one iteration."""

from __future__ import annotations

import logging
from abc import ABC, abstractmethod
from dataclasses import dataclass, field
from typing import Any, ClassVar

import torch
from torch import Tensor

from glx.errors import PlanningError
from glx.models.base import DynamicsModel
from glx.systems.base import System

log = logging.getLogger(__name__)


def check_horizon(name: str, value: int, minimum: int = 1) -> int:
    """``value`` as an int, or a ``ValueError`` naming ``method.<name>`` and the minimum."""
    if isinstance(value, bool) or not isinstance(value, int) or value < minimum:
        raise ValueError(f"method.{name} must be an integer >= {minimum}, got {value!r}")
    return int(value)


@dataclass(frozen=True)
class Proposal:
    """What a method proposes for one iteration.

    Attributes:
        actions: the action sequence to apply from ``x0``, `rollout_length x d_u`.
        target: the state the method steers to (x* or x̄0) in system coordinates,
            `d_x`, or ``None``.
        info: what to log under ``plan/``: scalars (objective values, iterations,
            times; also in TensorBoard) and per-restart lists (``metrics.jsonl`` only).
        segment_start: the step of the executed rollout where the informative
            segment begins (after ``M`` steering steps; 0 for a method that explores
            from x0), or ``None`` for a method without one (random).
        planned: the GP states the method's objective assumed along that segment,
            `S x d_f` (iGlob's eq. 17 rollout from x̄0, Glob's eq. 16 rollout from
            the predicted x_{M+1}, ...), or ``None``.
    """

    actions: Tensor
    target: Tensor | None = None
    info: dict[str, float | list[float]] = field(default_factory=dict)
    segment_start: int | None = None
    planned: Tensor | None = None


class Method(ABC):
    """An exploration method (paper §III).

    **What a method receives.** The run builds it as ``instantiate(cfg.method)``:
    only the keys of its own config, ``conf/method/<name>.yaml`` (its horizons —
    Table 1's for 41 samples per iteration, replaced on a system where they differ
    by ``conf/horizons/<name>_<system>.yaml`` — and its weights). A method that
    plans names its planner there (``planner: ${planner}``, see ``PlannedMethod``);
    the run passes nothing else.

    **What it is.** Class attributes name it: ``label`` (its ``conf/method/`` file's
    name, used in logs and reports), ``family`` (``baseline``, ``separate`` —
    search, then steer —, ``information`` — an informative trajectory from x0 — or
    ``global-local``), ``order`` (its place in tables: the baseline first, then
    the paper's methods in the paper's order, then those beyond the paper) and
    ``in_paper`` (one of the paper's four methods; a new method is not).

    **What it does.** ``propose`` gets the model fitted on all data so far and
    returns exactly ``rollout_length`` actions within the system's bounds, to be
    applied from ``x0``. Every method on a system executes the same number
    (Table 1); the run refuses a method whose ``rollout_length`` differs from the
    config's before any work.
    """

    label: ClassVar[str]
    family: ClassVar[str]
    order: ClassVar[int]
    in_paper: ClassVar[bool] = False

    @property
    @abstractmethod
    def rollout_length(self) -> int:
        """Actions executed per iteration."""

    @abstractmethod
    def propose(self, model: DynamicsModel, system: System,
                generator: torch.Generator) -> Proposal:
        """Plan one iteration's actions; ``generator`` drives any randomness."""


def propose_or_fall_back(method: Method, model: DynamicsModel, system: System,
                         generator: torch.Generator) -> tuple[Proposal, dict[str, Any]]:
    """``method.propose``, or uniform random actions where planning failed.

    A planning problem whose every restart ended non-finite or raised
    (``PlanningError``) leaves the iteration without a plan; the run then
    executes random actions for that iteration rather than stopping, and the
    returned ``plan`` info says so under ``fallback``. A proposal of the wrong
    shape is a bug in the method and stops the run.

    Returns:
        The proposal and a copy of its ``info`` to log under ``plan/``.
    """
    try:
        proposal = method.propose(model, system, generator)
    except PlanningError as err:
        log.warning("%s could not plan (%s); executing random actions this iteration",
                    type(method).__name__, err)
        actions = system.sample_actions(method.rollout_length, generator)
        return Proposal(actions=actions), {"fallback": f"random: {err}"}
    if proposal.actions.shape != (method.rollout_length, system.d_u):
        raise RuntimeError(f"{type(method).__name__} proposed actions of shape "
                           f"{tuple(proposal.actions.shape)}, expected "
                           f"({method.rollout_length}, {system.d_u})")
    return proposal, dict(proposal.info)
