"""Typed schema behind ``conf/config.yaml``, so a wrong type fails at composition.

The schema states types only: every value lives in the YAML files (``conf/``),
so each default has one home. The component groups (``system``, ``model``,
``method``, ``planner``) stay open (``Any``): each is checked by its class's
constructor, before any work starts.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from hydra.core.config_store import ConfigStore
from omegaconf import MISSING, OmegaConf


@dataclass
class EvaluationConfig:
    """Evaluation settings (paper §IV.B); see ``glx.evaluation.Evaluator``."""

    n_onestep: int = MISSING
    longterm_steps: int = MISSING
    n_trajectories: int = MISSING
    trajectory_length: int = MISSING
    starts_per_trajectory: int = MISSING
    seed: int = MISSING
    mape_eps: float = MISSING


@dataclass
class Horizon:
    """One method's entry of Table 1: ``M`` (steering steps) and/or ``T`` (exploration)."""

    M: int | None = None
    T: int | None = None


@dataclass
class GlxConfig:
    """A run: the four component groups, Table 1's horizons and the loop settings."""

    system: Any = MISSING
    system_name: str = MISSING  # set by each conf/system/ file; names it in logs and reports
    model: Any = MISSING
    method: Any = MISSING
    planner: Any = MISSING
    horizons: dict[str, Horizon] = field(default_factory=dict)
    evaluation: EvaluationConfig = field(default_factory=EvaluationConfig)
    seed: int = MISSING
    n_iter: int = MISSING
    rollout_length: int = MISSING
    resume: Any = MISSING  # true | false | auto, checked by glx.rundir.resume_mode
    eval_initial: bool = MISSING
    progress: bool = MISSING
    torch_threads: int | None = MISSING


def hydra_subdir(output_dir: str, resume: Any) -> str | None:
    """Where Hydra writes this launch's ``.hydra/`` files (``hydra.output_subdir``).

    A launch that may resume (``resume=true|auto``) a dir that already holds a run
    writes none, so the files of the launch that started the run stay as they were
    (and a refused resume changes nothing); any other launch writes ``.hydra``.
    """
    out = Path(output_dir)
    if resume in (True, "auto") and ((out / ".hydra" / "config.yaml").is_file()
                                     or (out / "checkpoint.pt").is_file()):
        return None
    return ".hydra"


def register() -> None:
    """Register the schema as ``glx_schema`` and glx's resolvers (used by ``conf/``)."""
    ConfigStore.instance().store(name="glx_schema", node=GlxConfig)
    OmegaConf.register_new_resolver("glx_hydra_subdir", hydra_subdir, replace=True)
    OmegaConf.register_new_resolver("glx_stem", lambda path: Path(str(path)).stem,
                                    replace=True)
