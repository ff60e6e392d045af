"""What a run dir holds and how to read it back: atomic writes, checkpoint, ``load_run``.

A run dir (``outputs/runs/...``) holds ``config.yaml`` (the resolved config),
``metrics.jsonl`` and ``tb/`` (glx.logging), ``data.npz`` (glx.data),
``model.pt`` (``DynamicsModel.save``), ``checkpoint.pt`` (below), and Hydra's
``.hydra/`` files of the launch that started the run.
"""

from __future__ import annotations

import logging
import shutil
from pathlib import Path
from typing import TYPE_CHECKING, Any, NamedTuple

import torch
from omegaconf import DictConfig, OmegaConf

from glx.errors import UsageError
from glx.io import atomic_write

if TYPE_CHECKING:
    from glx.models.base import DynamicsModel
    from glx.systems.base import System

CONFIG, CHECKPOINT, DATA, MODEL = "config.yaml", "checkpoint.pt", "data.npz", "model.pt"
#: the config keys a resumed run must share with the run it continues
RUN_IDENTITY = ("system", "model", "method", "planner", "horizons", "evaluation", "seed",
                "rollout_length")
log = logging.getLogger("glx.run")


def hydra_output_dir() -> Path:
    """The run dir Hydra made for this job."""
    from hydra.core.hydra_config import HydraConfig

    return Path(HydraConfig.get().runtime.output_dir)


# ----------------------------------------------------------------- checkpoint
def save_checkpoint(path: Path, state: dict[str, Any]) -> None:
    """What a resumed run needs after an iteration (tensors and numbers only)."""
    atomic_write(path, lambda fh: torch.save(state, fh))


def load_checkpoint(path: Path) -> dict[str, Any]:
    """The dict written by ``save_checkpoint``; a clear error if it cannot be read."""
    try:
        state = torch.load(path, weights_only=True)
        if not isinstance(state, dict) or "iteration" not in state:
            raise ValueError("not a glx checkpoint")
        return state
    except Exception as err:  # truncated, corrupt or foreign: refuse, never overwrite
        raise UsageError(f"{path} cannot be read ({type(err).__name__}: {err}); it was left "
                         "as it is: move it away and run with resume=false to start "
                         "this run dir afresh") from None


def resume_mode(value: Any) -> bool | str:
    """``resume`` as ``True``, ``False`` or ``"auto"``, or a ``UsageError`` naming the value."""
    if isinstance(value, bool) or value == "auto":
        return value
    raise UsageError(f"resume must be true, false or auto, got {value!r}")


def config_diff(saved: DictConfig, cfg: DictConfig,
                keys: tuple[str, ...] = RUN_IDENTITY) -> list[str]:
    """``key: saved -> new`` for every leaf under ``keys`` where the two configs differ.

    A component whose ``_target_`` differs is named once, by its class.
    """
    a = OmegaConf.to_container(saved, resolve=True)
    b = OmegaConf.to_container(cfg, resolve=True)
    out: list[str] = []

    def walk(x: Any, y: Any, path: str) -> None:
        if isinstance(x, dict) and isinstance(y, dict) and x.get("_target_") != y.get("_target_"):
            out.append(f"{path[1:]}: {x.get('_target_')} -> {y.get('_target_')}")
        elif isinstance(x, dict) and isinstance(y, dict):
            for k in sorted(set(x) | set(y), key=str):
                walk(x.get(k, "<unset>"), y.get(k, "<unset>"), f"{path}.{k}")
        elif x != y:
            out.append(f"{path[1:]}: {x!r} -> {y!r}")

    for key in keys:
        walk(a.get(key, "<unset>"), b.get(key, "<unset>"), f".{key}")
    return out


def check_resume(out: Path, cfg: DictConfig) -> bool:
    """Whether this run continues ``out``'s checkpoint; refuse what cannot be resumed.

    ``resume=false`` never resumes; ``resume=true`` needs a checkpoint and the same
    run identity (``RUN_IDENTITY``: system, model, method, planner, horizons,
    evaluation, seed, rollout length) as the run dir's own ``config.yaml``;
    ``resume=auto`` resumes where a checkpoint exists and starts afresh where none
    does (a re-launched sweep). ``n_iter`` may grow: that extends the run.
    """
    mode = resume_mode(cfg.resume)
    has_ckpt = (out / CHECKPOINT).exists()
    if mode is False or (mode == "auto" and not has_ckpt):
        return False
    if not has_ckpt:
        raise UsageError(f"resume=true but {out} holds no {CHECKPOINT}: there is no run to "
                         "continue (resume=auto starts afresh where there is none)")
    if not (out / CONFIG).is_file():
        raise UsageError(f"resume: {out} has a {CHECKPOINT} but no {CONFIG}; cannot check "
                         "that this command continues the same run")
    diff = config_diff(OmegaConf.load(out / CONFIG), cfg)
    if diff:
        shown = "; ".join(diff[:5]) + (f"; and {len(diff) - 5} more" if len(diff) > 5 else "")
        raise UsageError(f"resume: this command differs from the run in {out} in {shown}; "
                         f"resume with the run's own settings (its {CONFIG}) or start a "
                         "new run dir")
    return True


def remove_unused(out: Path) -> None:
    """Remove a run dir that holds nothing but Hydra's files (a refused launch's)."""
    if not out.is_dir():
        return
    entries = list(out.iterdir())
    if all(p.name == ".hydra" or p.suffix == ".log" for p in entries):
        shutil.rmtree(out)


# -------------------------------------------------------------- reading runs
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

    from glx.models.base import DynamicsModel

    run_dir = Path(run_dir)
    for name in (CONFIG, MODEL):
        if not (run_dir / name).is_file():
            raise FileNotFoundError(f"{run_dir} is not a finished glx run dir: no {name}")
    cfg = OmegaConf.load(run_dir / CONFIG)
    return LoadedRun(instantiate(cfg.system), DynamicsModel.load(run_dir / MODEL), cfg)
