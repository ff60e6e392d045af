"""What a run dir holds and how to read it back: the checkpoint, and ``load_run``.

A run dir (``outputs/runs/...``) holds ``config.yaml`` (the resolved config),
``metrics.jsonl`` and ``tb/`` (glx.logging), ``data.npz`` (glx.data),
``model.pt`` (``DynamicsModel.save``) and ``checkpoint.pt`` (below).
"""

from __future__ import annotations

import logging
from pathlib import Path
from typing import Any, NamedTuple

import torch
from omegaconf import DictConfig, OmegaConf

from glx.data import Transitions
from glx.models.base import DynamicsModel
from glx.systems.base import System

CONFIG, CHECKPOINT, DATA, MODEL = "config.yaml", "checkpoint.pt", "data.npz", "model.pt"
log = logging.getLogger("glx.run")


def hydra_output_dir() -> Path:
    """The run dir Hydra made for this job."""
    from hydra.core.hydra_config import HydraConfig

    return Path(HydraConfig.get().runtime.output_dir)


def save_checkpoint(path: Path, iteration: int, data: Transitions,
                    method_generator: torch.Generator) -> None:
    """What a resumed run needs after ``iteration``: the data and the method's RNG state."""
    torch.save({"iteration": iteration, "data": data.state_dict(),
                "method_generator": method_generator.get_state()}, path)


def load_checkpoint(path: Path) -> dict[str, Any]:
    """The dict written by ``save_checkpoint`` (``torch.load(weights_only=True)``)."""
    return torch.load(path, weights_only=True)


def restore(out: Path, data: Transitions, method_generator: torch.Generator) -> int | None:
    """Load ``out``'s checkpoint into ``data`` and the generator.

    Returns:
        The last completed iteration, or ``None`` when there is no checkpoint.
    """
    path = out / CHECKPOINT
    if not path.exists():
        log.info("resume=true but %s has no checkpoint: starting afresh", out)
        return None
    ckpt = load_checkpoint(path)
    data.load_state_dict(ckpt["data"])
    method_generator.set_state(ckpt["method_generator"])
    log.info("resuming %s after iteration %d", out, int(ckpt["iteration"]))
    return int(ckpt["iteration"])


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
