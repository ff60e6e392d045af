"""Whether a launch continues a run dir: ``resume=true|false|auto`` and the run identity.

A resumed run must be the same run: the config keys of ``RUN_IDENTITY`` must equal
those in the run dir's own ``config.yaml``; only ``n_iter`` may grow.
"""

from __future__ import annotations

from typing import Any

from omegaconf import DictConfig, OmegaConf

from glx.errors import UsageError
from glx.outputs import CHECKPOINT, CONFIG, RunDir

#: the config keys a resumed run must share with the run it continues
RUN_IDENTITY = ("system", "model", "method", "planner", "evaluation", "execution", "seed",
                "rollout_length")


#: the modes of ``resume``, as spelled on the command line (else it names a run dir there)
RESUME_MODES = ("true", "false", "auto")


def resume_mode(value: Any) -> bool | str:
    """``resume`` as ``True``, ``False`` or ``"auto"``, or a ``UsageError`` naming the value."""
    if isinstance(value, bool) or value == "auto":
        return value
    *first, last = RESUME_MODES
    raise UsageError(f"resume must be {', '.join(first)} or {last}, got {value!r}")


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


def check_resume(run_dir: RunDir, cfg: DictConfig) -> bool:
    """Whether this run continues the checkpoint in ``run_dir``; refuse what cannot be resumed.

    ``resume=false`` never resumes; ``resume=true`` needs a checkpoint and the same
    run identity (``RUN_IDENTITY``: system, model, method, planner,
    evaluation, seed, rollout length) as the run dir's own ``config.yaml``;
    ``resume=auto`` resumes where a checkpoint exists and starts afresh where none
    does (a re-launched sweep). ``n_iter`` may grow: that extends the run.
    """
    mode = resume_mode(cfg.resume)
    out = run_dir.path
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
