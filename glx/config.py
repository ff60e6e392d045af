"""Typed schema behind ``conf/config.yaml``, so a wrong type fails at composition.

The schema states types only: every value lives in the YAML files (``conf/``),
so each default has one home. The component groups (``system``, ``model``,
``method``, ``planner``) stay open (``Any``): each is checked by its class's
constructor, before any work starts.
"""

from __future__ import annotations

import json
import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from hydra.core.config_store import ConfigStore
from omegaconf import MISSING, OmegaConf

from glx.outputs import CHECKPOINT, HYDRA, HYDRA_CONFIG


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
    reachable_n: int = MISSING
    reachable_rollouts: int = MISSING
    reachable_seed: int = MISSING


@dataclass
class ExecutionConfig:
    """How a plan is executed (``glx.execution``)."""

    replan_every: int | None = MISSING


@dataclass
class GlxConfig:
    """A run: the four component groups and the loop settings.

    A method's horizons (Table 1) are its own keys (``method.M``, ``method.T``), derived
    from ``rollout_length`` by the method's class where they are left unset.
    """

    system: Any = MISSING
    system_name: str = MISSING  # set by each conf/system/ file; names it in logs and reports
    model: Any = MISSING
    method: Any = MISSING
    planner: Any = MISSING
    evaluation: EvaluationConfig = field(default_factory=EvaluationConfig)
    execution: ExecutionConfig = field(default_factory=ExecutionConfig)
    seed: int = MISSING
    n_iter: int = MISSING
    rollout_length: int = MISSING
    resume: Any = MISSING  # true | false | auto, checked by glx.resuming.resume_mode
    eval_initial: bool = MISSING
    progress: bool = MISSING
    torch_threads: int | None = MISSING
    objective: str = MISSING  # the final record's value that python -m glx returns


def flatten_config(tree: dict[str, Any], prefix: str = "") -> dict[str, Any]:
    """A config tree as ``{"model.fit_starts": 3, ...}``: scalars and ``None`` as they
    are, lists (and other values) as JSON strings."""
    out: dict[str, Any] = {}
    for key, value in tree.items():
        if isinstance(value, dict):
            out.update(flatten_config(value, f"{prefix}{key}."))
        elif value is None or isinstance(value, bool | int | float | str):
            out[f"{prefix}{key}"] = value
        else:
            out[f"{prefix}{key}"] = json.dumps(value)
    return out


def hydra_subdir(output_dir: str, resume: Any) -> str | None:
    """Where Hydra writes this launch's ``.hydra/`` files (``hydra.output_subdir``).

    A launch that may resume (``resume=true|auto``) a dir that already holds a run
    writes none, so the files of the launch that started the run stay as they were
    (and a refused resume changes nothing); any other launch writes ``.hydra``.
    """
    out = Path(output_dir)
    if resume in (True, "auto") and ((out / HYDRA_CONFIG).is_file()
                                     or (out / CHECKPOINT).is_file()):
        return None
    return HYDRA


def group_options(group: str) -> list[str]:
    """The options of a config group (``system``, ``method``, ...): its files in
    ``conf/<group>/``, sorted by name."""
    from importlib.resources import files

    folder = files("glx.conf") / group
    return sorted(p.name[:-5] for p in folder.iterdir() if p.name.endswith(".yaml"))


def group_file(group: str, option: str) -> dict[str, Any]:
    """The content of ``conf/<group>/<option>.yaml`` as a plain dict (unresolved)."""
    from importlib.resources import files

    text = (files("glx.conf") / group / f"{option}.yaml").read_text()
    return OmegaConf.to_container(OmegaConf.create(text), resolve=False)


#: the primary config, ``conf/<PRIMARY>.yaml`` (``@hydra.main``'s ``config_name``)
PRIMARY = "config"


def glx_defaults() -> dict[str, Any]:
    """glx's defaults as ``python -m glx`` composes them without overrides, flattened and
    unresolved: the primary config's own settings and each group's default option
    (``planner.ms_dtol``, ``evaluation.reachable_n``, ...)."""
    from importlib.resources import files

    text = (files("glx.conf") / f"{PRIMARY}.yaml").read_text()
    tree = OmegaConf.to_container(OmegaConf.create(text), resolve=False)
    out = flatten_config({k: v for k, v in tree.items() if k not in ("defaults", "hydra")})
    for entry in tree["defaults"]:
        if isinstance(entry, dict) and not any(k.startswith("override") for k in entry):
            (group, option), = entry.items()
            out.update(flatten_config(group_file(group, option), f"{group}."))
    return out


def evaluation_settings(cfg: Any) -> dict[str, Any]:
    """What a run's evaluation samples depend on, resolved: its ``system`` and
    ``evaluation`` settings and its ``rollout_length`` (the visited states' horizon)."""
    return {"system": OmegaConf.to_container(cfg.system, resolve=True),
            "evaluation": OmegaConf.to_container(cfg.evaluation, resolve=True),
            "rollout_length": int(cfg.rollout_length)}


def safe_name(text: Any) -> str:
    """``text`` usable as one path component: ``dmc:cartpole/swingup`` ->
    ``dmc-cartpole-swingup`` (run dirs are named by ``system_name``)."""
    return re.sub(r"[^A-Za-z0-9._+-]+", "-", str(text)).strip("-") or "run"


def run_name(method: str, system_name: Any, seed: Any) -> str:
    """``<method>_<system>_seed<k>``, how a run dir is named after its time stamp (or, in a
    sweep, its job number): ``conf/config.yaml`` and ``glx.api`` both name it so."""
    return f"{method}_{safe_name(system_name)}_seed{seed}"


def register() -> None:
    """Register the schema as ``glx_schema`` and glx's resolvers (used by ``conf/``)."""
    ConfigStore.instance().store(name="glx_schema", node=GlxConfig)
    OmegaConf.register_new_resolver("glx_hydra_subdir", hydra_subdir, replace=True)
    OmegaConf.register_new_resolver("glx_stem", lambda path: Path(str(path)).stem,
                                    replace=True)
    OmegaConf.register_new_resolver("glx_run_name", run_name, replace=True)
    # the run-dir pattern of earlier versions' saved hydra.yaml files used it
    OmegaConf.register_new_resolver("glx_safe", safe_name, replace=True)
