"""Typed schema behind ``conf/config.yaml``, so a wrong type fails at composition.

The component groups (``system``, ``model``, ``method``, ``planner``) stay open
(``Any``): each is checked by its class's constructor, before any work starts.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

from hydra.core.config_store import ConfigStore


@dataclass
class EvaluationConfig:
    """Evaluation settings (paper §IV.B); see ``glx.evaluation.Evaluator``."""

    n_onestep: int = 1250
    horizon: int = 10
    n_trajectories: int = 6
    trajectory_length: int = 60
    starts_per_trajectory: int = 10
    seed: int = 2022
    mape_eps: float = 1e-6


@dataclass
class Horizon:
    """One method's entry of Table 1: ``M`` (steering steps) and/or ``T`` (exploration)."""

    M: int | None = None
    T: int | None = None


@dataclass
class GlxConfig:
    """A run: the four component groups, Table 1's horizons and the loop settings."""

    system: Any = None
    model: Any = None
    method: Any = None
    planner: Any = None
    horizons: dict[str, Horizon] = field(default_factory=dict)
    evaluation: EvaluationConfig = field(default_factory=EvaluationConfig)
    seed: int = 0
    n_iter: int = 4
    rollout_length: int = 41
    resume: bool = False
    eval_initial: bool = False
    progress: bool = True
    torch_threads: int | None = 1


def register() -> None:
    """Register the schema as ``glx_schema`` (used by ``conf/config.yaml``)."""
    ConfigStore.instance().store(name="glx_schema", node=GlxConfig)
