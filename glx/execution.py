"""How an iteration's plan meets the true system: open loop, or re-planned every k steps.

Open loop (the paper's, ``execution.replan_every`` unset or ``>= rollout_length``): the
method plans ``rollout_length`` actions from x0 and all of them are executed.

Closed loop (``replan_every=k``, or a method's own interval such as greedy's 1): after
every ``k`` executed steps the model is conditioned on the iteration's new transitions
with its hyperparameters held (``DynamicsModel.condition``, a block update of the
Cholesky factor; the refit stays once per iteration, after the rollout), and the method
plans the rest of the iteration from the observed state (``Method.replan``: each
method's own rule, a shrinking horizon). A re-plan that fails numerically keeps the
previous plan's remaining actions and says so. Every re-plan is recorded: the step,
where the system was (box coordinates), what it cost and how long it took, and its
planned path (``glx.data.Paths``' re-plan rows).
"""

from __future__ import annotations

import logging
import time
from dataclasses import dataclass, field
from typing import Any

import torch
from torch import Tensor

from glx.errors import numerical_errors
from glx.methods.base import Method, Proposal, Replan, propose_or_fall_back
from glx.models.base import DynamicsModel
from glx.systems.base import System

log = logging.getLogger(__name__)


def replan_interval(method: Method, replan_every: int | None) -> int:
    """Steps between re-plans: the method's own interval, else ``replan_every``, else the
    whole rollout (open loop)."""
    every = method.replan_every or replan_every or method.rollout_length
    return min(int(every), method.rollout_length)


@dataclass
class Executed:
    """An iteration's plan and what the true system did with it.

    Attributes:
        proposal: the opening proposal (its target and segment start describe the
            iteration).
        plan: what to log under ``plan/`` (the opening's info, ``replans`` and their
            count and time).
        actions: the executed actions, clipped to the bounds, `H x d_u`.
        states: the visited states, `(H+1) x d_x` (``H`` < the rollout length where a
            state became non-finite: the rollout stops before it).
        stopped: whether the rollout was cut at a non-finite state.
        replans: per re-plan, ``(step, observed state d_x, its proposal, the mean
            rollout of its actions from there under the conditioned model (S+1) x d_f)``.
        seconds: time spent planning and executing, by phase.
    """

    proposal: Proposal
    plan: dict[str, Any]
    actions: Tensor
    states: Tensor
    stopped: bool = False
    replans: list[tuple[int, Tensor, Proposal, Tensor]] = field(default_factory=list)
    seconds: dict[str, float] = field(default_factory=dict)


def execute(method: Method, model: DynamicsModel, system: System, generator: torch.Generator,
            replan_every: int | None = None) -> Executed:
    """Plan from x0, then execute, re-planning every ``replan_interval`` steps."""
    t = time.perf_counter()
    proposal, plan = propose_or_fall_back(method, method.planning_model(model), system,
                                          generator)
    seconds = {"plan": time.perf_counter() - t, "execute": 0.0}
    every, length = replan_interval(method, replan_every), method.rollout_length
    if "fallback" in plan:  # no plan to re-plan from (no target, no segment): open loop
        every = length
    state, current, model_now = system.x0, proposal.actions, model
    done_a, done_x, replans = [], [system.x0[None]], []
    while sum(len(a) for a in done_a) < length:
        step = sum(len(a) for a in done_a)
        chunk = system.clip(current[:min(every, length - step)])
        t = time.perf_counter()
        states = system.rollout(chunk, state)
        seconds["execute"] += time.perf_counter() - t
        finite = torch.isfinite(states).all(-1)
        if not bool(finite.all()):  # keep what came before the first non-finite state
            keep = max(int((~finite).nonzero()[0, 0]) - 1, 0)
            done_a.append(chunk[:keep])
            done_x.append(states[1:keep + 1])
            log.warning("the true system's state became non-finite; the rollout stops "
                        "after %d of %d actions", step + keep, length)
            return _finish(proposal, plan, done_a, done_x, replans, seconds, stopped=True)
        done_a.append(chunk)
        done_x.append(states[1:])
        state, current, step = states[-1], current[len(chunk):], step + len(chunk)
        if step >= length:
            break
        t = time.perf_counter()
        try:
            model_now = model_now.condition(system.features(states[:-1]), chunk,
                                            system.features(states[1:]))
        except numerical_errors() as err:  # the rest of the plan, open loop
            log.warning("the model could not be conditioned at step %d (%s); executing the "
                        "plan's remaining %d actions without re-planning", step, err,
                        length - step)
            plan = {**plan, "replan/fallback": f"conditioning at step {step}: {err}"}
            every = length
            continue
        replanned, info = _replan(method, method.planning_model(model_now), system,
                                  generator, Replan(state, step, length - step, proposal),
                                  current)
        seconds["plan"] += time.perf_counter() - t
        with torch.no_grad():
            path = model_now.mean_rollout(system.features(state)[None],
                                          replanned.actions[None], variance=False)[0][0]
        current = replanned.actions
        replans.append((step, state, replanned, info, path))
    return _finish(proposal, plan, done_a, done_x, replans, seconds)


def _replan(method: Method, model: DynamicsModel, system: System, generator: torch.Generator,
            situation: Replan, remaining: Tensor) -> tuple[Proposal, dict[str, Any]]:
    """``method.replan``; where it fails numerically, the previous plan's rest."""
    t = time.perf_counter()
    try:
        proposal = method.replan(model, system, generator, situation)
    except numerical_errors() as err:
        log.warning("%s could not re-plan at step %d (%s); executing the previous plan's "
                    "remaining actions", type(method).__name__, situation.step, err)
        return (Proposal(actions=remaining, target=situation.opening.target),
                {"fallback": f"previous plan: {err}"})
    if proposal.actions.shape != (situation.steps_left, system.d_u):
        raise RuntimeError(f"{type(method).__name__}.replan proposed actions of shape "
                           f"{tuple(proposal.actions.shape)}, expected "
                           f"({situation.steps_left}, {system.d_u})")
    return proposal, {**proposal.info, "time": time.perf_counter() - t}


def _finish(proposal: Proposal, plan: dict[str, Any], done_a: list[Tensor],
            done_x: list[Tensor], replans: list, seconds: dict[str, float],
            stopped: bool = False) -> Executed:
    actions, states = torch.cat(done_a), torch.cat(done_x)
    plan = dict(plan)
    if replans:
        plan["replans"] = [{"step": step, **{k: v for k, v in info.items()
                                              if not k.endswith("/fvals")}}
                           for step, _, _, info, _ in replans]
        plan["replan/count"] = len(replans)
        plan["replan/time"] = sum(r[3].get("time", 0.0) for r in replans)
    return Executed(proposal, plan, actions, states, stopped,
                    [(step, state, p, path) for step, state, p, _, path in replans], seconds)
