"""The ``Method`` base: proposes the action sequence to execute in one iteration."""

from __future__ import annotations

import logging
from abc import ABC, abstractmethod
from dataclasses import dataclass, field
from typing import Any, ClassVar

import torch
from torch import Tensor

from glx.errors import numerical_errors
from glx.models.base import DynamicsModel
from glx.systems.base import System

log = logging.getLogger(__name__)


def check_horizon(name: str, value: int, minimum: int = 1) -> int:
    """``value`` as an int, or a ``ValueError`` naming ``method.<name>`` and the minimum."""
    if isinstance(value, bool) or not isinstance(value, int) or value < minimum:
        raise ValueError(f"method.{name} must be an integer >= {minimum}, got {value!r}")
    return int(value)


def derived_horizon(name: str, value: int | None, derived: int, rule: str,
                    minimum: int = 1) -> int:
    """A horizon that the rollout length fixes: ``derived`` (by ``rule``, e.g.
    ``"rollout_length - 1 = 40"``) where ``value`` is unset (``None``), else ``value``,
    refused where it differs. A one-line ``ValueError`` names what is wrong."""
    if value is not None and check_horizon(name, value, minimum) != derived:
        raise ValueError(f"method.{name}={value} does not add up: this method needs "
                         f"{name} = {rule}; leave method.{name} unset to derive it")
    if derived < minimum:
        raise ValueError(f"method.{name} = {rule} must be >= {minimum}: the rollout is too "
                         "short for this method's horizons")
    return derived


def split_horizons(rollout_length: int, extra: int, M: int | None, T: int | None, *,
                   kept: str, default: int, minimum_M: int = 1) -> tuple[int, int]:
    """``(M, T)`` with ``M + extra + T = rollout_length`` (Table 1's sums).

    Either horizon may be set and the other follows; where neither is, ``kept``
    (``"M"`` or ``"T"``) takes ``default``; where both are, they must add up.

    Args:
        extra: actions executed besides the two phases (Glob's ``u*``: 1).
        minimum_M: the least ``M`` (0 where the scored segment may start at x0).
    """
    if M is None and T is None:
        M, T = (default, None) if kept == "M" else (None, default)
    plus = f" - {extra}" if extra else ""
    if M is not None and T is not None and check_horizon("M", M, minimum_M) + extra + \
            check_horizon("T", T) != rollout_length:
        raise ValueError(f"method.M={M} and method.T={T} do not add up: this method executes "
                         f"M{plus.replace('-', '+')} + T = {M + extra + T} actions per iteration"
                         f", rollout_length={rollout_length}; set one and the other follows")
    if T is None:
        M = check_horizon("M", M, minimum_M)
        free = rollout_length - extra - M
        return M, derived_horizon("T", T, free, f"rollout_length{plus} - M = "
                                  f"{rollout_length}{plus} - {M} = {free}")
    T = check_horizon("T", T)
    free = rollout_length - extra - T
    return derived_horizon("M", M, free, f"rollout_length{plus} - T = {rollout_length}{plus}"
                           f" - {T} = {free}", minimum_M), T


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
    only the keys of its own config, ``conf/method/<name>.yaml``. Every method's
    file passes the run's ``rollout_length`` (``rollout_length: ${rollout_length}``),
    which this base class's constructor takes: every method on a system executes
    that many actions per iteration (Table 1). A method's horizons are derived from
    it by a rule of the method's class (Table 1's sums: Sepa ``M = L - 1``, Glob
    ``M = L - 1 - T``, ...), so they are set in the YAML only where a user overrides
    them. A method that plans names its planner there too (``planner: ${planner}``,
    see ``PlannedMethod``); the run passes nothing else.

    **What it is.** Class attributes name it: ``label`` (its ``conf/method/`` file's
    name, used in logs and reports), ``family`` (``baseline``, ``separate`` —
    search, then steer —, ``information`` — an informative trajectory from x0 — or
    ``global-local``), ``order`` (its place in tables: the baseline first, then
    the paper's methods in the paper's order, then those beyond the paper) and
    ``in_paper`` (one of the paper's four methods; a new method is not) and
    ``from_field`` (one of the field's standard methods, such as greedy or OPAX).

    **What it does.** ``propose`` gets the model fitted on all data so far and
    returns exactly ``rollout_length`` actions within the system's bounds, to be
    applied from ``x0``; a proposal of another shape stops the run.
    ``resolved_settings`` names the values the method derived (its horizons), which
    the run writes into its ``config.yaml``.
    """

    label: ClassVar[str]
    family: ClassVar[str]
    order: ClassVar[int]
    in_paper: ClassVar[bool] = False
    #: one of the field's standard methods (a baseline from the literature, not glx's own)
    from_field: ClassVar[bool] = False
    #: the method's own re-planning interval, where it has one (greedy: every step);
    #: ``None`` follows ``execution.replan_every``
    replan_every: ClassVar[int | None] = None

    def __init__(self, *, rollout_length: int) -> None:
        self._rollout_length = check_horizon("rollout_length", rollout_length)

    @property
    def rollout_length(self) -> int:
        """Actions executed per iteration."""
        return self._rollout_length

    def resolved_settings(self) -> dict[str, Any]:
        """Settings the method derived itself (its horizons), by config key."""
        return {}

    def planning_model(self, model: DynamicsModel) -> Any:
        """The model as this method plans with it (default: the model itself; a planned
        method may raise its noise to a planning floor, ``PlannedMethod``)."""
        return model

    @abstractmethod
    def propose(self, model: DynamicsModel, system: System,
                generator: torch.Generator) -> Proposal:
        """Plan one iteration's actions; ``generator`` drives any randomness."""

    def replan(self, model: DynamicsModel, system: System, generator: torch.Generator,
               situation: Replan) -> Proposal:
        """Plan the rest of an iteration from an observed state (closed-loop execution):
        exactly ``situation.steps_left`` actions, under ``model`` conditioned on what the
        iteration has seen so far. Optional: a method without it runs open loop only
        (``execution.replan_every`` is refused for it before any work)."""
        raise NotImplementedError(f"{type(self).__name__} cannot re-plan within an "
                                  "iteration")

    @classmethod
    def can_replan(cls) -> bool:
        """Whether the method implements ``replan``."""
        return cls.replan is not Method.replan


@dataclass(frozen=True)
class Replan:
    """Where a closed-loop iteration re-plans (``Method.replan``).

    Attributes:
        state: the observed system state, `d_x`.
        step: actions executed so far in this iteration.
        steps_left: actions still to plan and execute (``rollout_length - step``).
        opening: the iteration's first proposal (its target, its informative segment's
            start, its actions), which a method may keep parts of.
    """

    state: Tensor
    step: int
    steps_left: int
    opening: Proposal


def propose_or_fall_back(method: Method, model: DynamicsModel, system: System,
                         generator: torch.Generator) -> tuple[Proposal, dict[str, Any]]:
    """``method.propose``, or uniform random actions where planning failed.

    A planning problem whose every restart ended non-finite (``PlanningError``), or
    another numerical failure while planning (``glx.errors.numerical_errors``: a
    covariance with no Cholesky factor), leaves the iteration without a plan; the run
    then executes random actions for that iteration rather than stopping, and the
    returned ``plan`` info says so under ``fallback``. Any other exception, and a
    proposal of the wrong shape, is a bug in the method and stops the run.

    Returns:
        The proposal and a copy of its ``info`` to log under ``plan/``.
    """
    try:
        proposal = method.propose(model, system, generator)
    except numerical_errors() as err:
        log.warning("%s could not plan (%s); executing random actions this iteration",
                    type(method).__name__, err)
        actions = system.sample_actions(method.rollout_length, generator)
        return Proposal(actions=actions), {"fallback": f"random: {err}"}
    if proposal.actions.shape != (method.rollout_length, system.d_u):
        raise RuntimeError(f"{type(method).__name__} proposed actions of shape "
                           f"{tuple(proposal.actions.shape)}, expected "
                           f"({method.rollout_length}, {system.d_u})")
    return proposal, dict(proposal.info)
