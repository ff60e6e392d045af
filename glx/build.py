"""Build a run's components from its config, checking everything before any work."""

from __future__ import annotations

from typing import Any, NamedTuple

import torch
from hydra.errors import InstantiationException
from hydra.utils import instantiate
from omegaconf import DictConfig
from omegaconf.errors import MissingMandatoryValue

from glx.errors import UsageError
from glx.evaluation import Evaluator
from glx.execution import replan_interval
from glx.methods.base import Method
from glx.models.base import DynamicsModel
from glx.outputs import SCALAR_METRICS, SCORES
from glx.systems.base import System
from glx.types import DTYPE


class Components(NamedTuple):
    """What ``build`` makes from a config."""

    system: System
    model: DynamicsModel
    method: Method
    evaluator: Evaluator


def _make(cfg: DictConfig, key: str, **kwargs: Any) -> Any:
    """``instantiate(cfg[key])``; a component's refusal becomes a one-line ``UsageError``."""
    try:
        return instantiate(cfg[key], **kwargs)
    except (MissingMandatoryValue, InstantiationException) as err:
        cause = err.__cause__ if isinstance(err, InstantiationException) else err
        if isinstance(cause, MissingMandatoryValue):
            raise UsageError(f"{cause.full_key} has no value: set {cause.full_key}=...") from None
        if isinstance(cause, ValueError | FileNotFoundError):
            raise UsageError(f"{key} ({cfg[key]._target_}): {cause}") from None
        raise


def model_kwargs(system: System) -> dict[str, Any]:
    """The constructor keywords every model receives from its system (see ``DynamicsModel``)."""
    lo, hi = system.feature_bounds()
    return {"input_low": torch.cat([lo, system.u_min]).to(DTYPE).tolist(),
            "input_high": torch.cat([hi, system.u_max]).to(DTYPE).tolist(),
            "d_f": system.d_f,
            "invariant_dims": [system.feature_names.index(n)
                               for n in system.invariant_features]}


def _check_execution(cfg: DictConfig, model: DynamicsModel, method: Method) -> None:
    """Closed-loop execution (``execution.replan_every``, or a method that re-plans by
    itself, such as greedy) needs a method that re-plans and a model it can condition."""
    every = cfg.execution.replan_every
    if every is not None and (isinstance(every, bool) or not isinstance(every, int)
                              or every < 1):
        raise UsageError(f"execution.replan_every must be null or an integer >= 1, got "
                         f"{every!r}")
    if replan_interval(method, every) >= int(cfg.rollout_length):
        return  # the whole rollout between re-plans: open loop
    said = (f"execution.replan_every={every}" if every is not None
            else f"method={type(method).label} (it re-plans as it goes)")
    if not method.can_replan():
        raise UsageError(f"{said}: {type(method).__name__} cannot re-plan within an "
                         "iteration (it has no replan); leave it null")
    if type(model).condition is DynamicsModel.condition:
        raise UsageError(f"{said}: {type(model).__name__} cannot be conditioned on new "
                         "transitions (it has no condition); leave it null")


def build_planning(cfg: DictConfig, system: System) -> tuple[DynamicsModel, Method]:
    """The run's model (for ``system``) and method, checked together."""
    model: DynamicsModel = _make(cfg, "model", **model_kwargs(system))
    method: Method = _make(cfg, "method")
    _check_execution(cfg, model, method)
    return model, method


def build(cfg: DictConfig) -> Components:
    """Instantiate the run's components from ``cfg`` and check them before any work."""
    for key in ("n_iter", "rollout_length"):
        if int(cfg[key]) < 1:
            raise UsageError(f"{key} must be a positive integer, got {cfg[key]}")
    objectives = (*SCORES, *SCALAR_METRICS)
    if cfg.get("objective", SCORES[0]) not in objectives:
        raise UsageError(f"objective must be one of {', '.join(objectives)}, got "
                         f"{cfg.objective!r}")
    system: System = _make(cfg, "system")
    model, method = build_planning(cfg, system)
    try:
        evaluator = Evaluator(system, **cfg.evaluation, rollout_length=int(cfg.rollout_length))
    except ValueError as err:
        raise UsageError(str(err)) from None
    return Components(system, model, method, evaluator)
