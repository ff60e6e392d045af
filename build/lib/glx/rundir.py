"""What a run dir holds and how to read it back: the checkpoint, and ``load_run``.

A run dir (``outputs/runs/...``) holds ``config.yaml`` (the resolved config),
``metrics.jsonl`` and ``tb/`` (glx.logging), ``data.npz`` (glx.data),
``model.pt`` (``DynamicsModel.save``) and ``checkpoint.pt`` (below).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any, NamedTuple

import torch
from omegaconf import DictConfig, OmegaConf

from glx.data import Transitions
from glx.models.base import DynamicsModel
from glx.systems.base import System

CONFIG, CHECKPOINT, DATA, MODEL = "config.yaml", "checkpoint.pt", "data.npz", "model.pt"


def save_checkpoint(path: Path, iteration: int, data: Transitions,
                    method_generator: torch.Generator) -> None:
    """What a resumed run needs after ``iteration``: the data and the method's RNG state."""
    torch.save({"iteration": iteration, "data": data.state_dict(),
                "method_generator": method_generator.get_state()}, path)


def load_checkpoint(path: Path) -> dict[str, Any]:
    """The dict written by ``save_checkpoint`` (``torch.load(weights_only=True)``)."""
    return torch.load(path, weights_only=True)


class LoadedRun(NamedTuple):
    """A finished (or interrupted) run, as ``glx.load_run`` returns it."""

    system: System
    model: DynamicsModel
    config: DictConfig


def load_run(run_dir: str | Path) -> LoadedRun:
    """The system, the last fitted model and the resolved config of a run dir.

    Example::

        system, model, cfg = glx.load_run("outputs/runs/<time>_iglob_cartpole_seed0")
        x, u = system.sample_states(5, gen), system.sample_actions(5, gen)
        mean, var = model.predict(system.features(x), u)  # next GP states
    """
    from hydra.utils import instantiate

    run_dir = Path(run_dir)
    for name in (CONFIG, MODEL):
        if not (run_dir / name).is_file():
            raise FileNotFoundError(f"{run_dir} is not a finished glx run dir: no {name}")
    cfg = OmegaConf.load(run_dir / CONFIG)
    system = instantiate(cfg.system)
    return LoadedRun(system, DynamicsModel.load(run_dir / MODEL), cfg)
