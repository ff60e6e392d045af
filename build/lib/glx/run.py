"""The active-learning loop of Algorithms 1 and 2: build, resume, iterate."""

from __future__ import annotations

import logging
from pathlib import Path
from typing import Any, NamedTuple

import numpy as np
import torch
from hydra.errors import InstantiationException
from hydra.utils import instantiate
from omegaconf import DictConfig, OmegaConf
from tqdm import tqdm

from glx import rundir
from glx.data import Transitions
from glx.evaluation import Evaluator, entropy_sum, planned_entropy_sum, target_info
from glx.logging import PHASES, RunLogger, peak_rss_mb, phase_timer
from glx.methods.base import Method
from glx.models.base import DynamicsModel, model_kwargs
from glx.systems.base import System

log = logging.getLogger(__name__)


class Components(NamedTuple):
    system: System
    model: DynamicsModel
    method: Method
    evaluator: Evaluator


def _make(cfg: DictConfig, key: str, **kwargs: Any) -> Any:
    """``instantiate(cfg[key])``, re-raising a component's own ``ValueError`` unwrapped."""
    try:
        return instantiate(cfg[key], **kwargs)
    except InstantiationException as err:
        if isinstance(err.__cause__, ValueError):
            raise ValueError(f"{key} ({cfg[key]._target_}): {err.__cause__}") from None
        raise


def build(cfg: DictConfig) -> Components:
    """Instantiate the run's components from ``cfg`` and check them before any work."""
    for key in ("n_iter", "rollout_length"):
        if int(cfg[key]) < 1:
            raise ValueError(f"{key} must be a positive integer, got {cfg[key]}")
    system: System = _make(cfg, "system")
    model: DynamicsModel = _make(cfg, "model", **model_kwargs(system))
    method: Method = _make(cfg, "method")
    if method.rollout_length != int(cfg.rollout_length):
        raise ValueError(
            f"method {cfg.method._target_} executes {method.rollout_length} actions per "
            f"iteration but every method on this system must execute rollout_length="
            f"{cfg.rollout_length} (Table 1); check the method's horizons")
    return Components(system, model, method, Evaluator(system, **cfg.evaluation))


def _seeds(seed: int) -> tuple[int, int]:
    """Independent seeds for the initial data and for the method, from ``seed``."""
    init, method = np.random.SeedSequence(seed).generate_state(2)
    return int(init), int(method)


def _fit(model: DynamicsModel, system: System, data: Transitions) -> None:
    model.fit(system.features(data.x), data.u, system.features(data.x_next))


def run(cfg: DictConfig, output_dir: str | Path | None = None) -> list[dict[str, Any]]:
    """Run one active-learning experiment; return the per-iteration records.

    Writes the run dir's files (see ``glx.rundir``) under ``output_dir`` (default:
    the Hydra run dir). With ``resume=true`` a run continues after its last
    completed iteration.
    """
    out = Path(output_dir) if output_dir is not None else _hydra_output_dir()
    out.mkdir(parents=True, exist_ok=True)
    torch.manual_seed(int(cfg.seed))
    np.random.seed(int(cfg.seed) % 2**32)
    if cfg.get("torch_threads"):
        torch.set_num_threads(int(cfg.torch_threads))
    system, model, method, evaluator = build(cfg)
    OmegaConf.save(cfg, out / rundir.CONFIG, resolve=True)
    init_seed, method_seed = _seeds(int(cfg.seed))
    method_gen = torch.Generator().manual_seed(method_seed)
    data = Transitions(system.d_x, system.d_u)
    ckpt_path = out / rundir.CHECKPOINT
    resume = bool(cfg.resume) and ckpt_path.exists()
    start = 1
    if resume:
        ckpt = rundir.load_checkpoint(ckpt_path)
        data.load_state_dict(ckpt["data"])
        method_gen.set_state(ckpt["method_generator"])
        start = int(ckpt["iteration"]) + 1
        log.info("resuming %s after iteration %d", out, start - 1)
    else:
        if cfg.resume:
            log.info("resume=true but %s has no checkpoint: starting afresh", out)
        # D_init: one random rollout from x0, shared by all methods of a seed.
        init_gen = torch.Generator().manual_seed(init_seed)
        actions = system.sample_actions(int(cfg.rollout_length), init_gen)
        data.append(system.rollout(actions), actions, 0)
        data.save(out / rundir.DATA)
    logger = RunLogger(out, keep_before=start if resume else None)
    try:
        _loop(cfg, out, system, model, method, evaluator, data, method_gen, logger, start,
              eval_initial=bool(cfg.eval_initial) and not resume)
    finally:
        logger.close()
    return logger.records


def _loop(cfg: DictConfig, out: Path, system: System, model: DynamicsModel, method: Method,
          evaluator: Evaluator, data: Transitions, method_gen: torch.Generator,
          logger: RunLogger, start: int, eval_initial: bool) -> None:
    """Iterations ``start..n_iter``: propose, execute, append, refit, evaluate, save."""
    times: dict[str, float] = {}
    with phase_timer(times, "fit"):
        _fit(model, system, data)
    if eval_initial:
        logger.log({"iteration": 0, "n_samples": len(data), **evaluator(model, data.visited()),
                    "time": dict(times), "peak_rss_mb": peak_rss_mb()})
        times = {}  # the D_init fit is reported by iteration 0
    n_iter = int(cfg.n_iter)
    f0 = system.features(system.x0)
    for i in tqdm(range(start, n_iter + 1), desc=type(method).__name__, unit="iter",
                  initial=start - 1, total=n_iter, disable=not cfg.progress):
        with phase_timer(times, "plan"):
            proposal = method.propose(model, system, method_gen)
        if proposal.actions.shape != (method.rollout_length, system.d_u):
            raise RuntimeError(f"{type(method).__name__} proposed actions of shape "
                               f"{tuple(proposal.actions.shape)}, expected "
                               f"({method.rollout_length}, {system.d_u})")
        actions = system.clip(proposal.actions)
        with phase_timer(times, "execute"):
            states = system.rollout(actions)
        plan = {**proposal.info, "entropy_planned": planned_entropy_sum(model, f0, actions)}
        entropy = entropy_sum(model, system.features(states), actions)  # eq. 26, planning model
        if proposal.target is not None:
            plan.update(target_info(system, model, proposal.target, states))
        data.append(states, actions, i)
        data.save(out / rundir.DATA)  # collected data survive a failure below
        with phase_timer(times, "fit"):
            _fit(model, system, data)
        with phase_timer(times, "evaluate"):
            metrics = evaluator(model, data.visited())
        logger.log({"iteration": i, "n_samples": len(data), **metrics, "entropy_sum": entropy,
                    "plan": plan, "time": {k: times.get(k, 0.0) for k in PHASES},
                    "peak_rss_mb": peak_rss_mb()})
        model.save(out / rundir.MODEL)
        rundir.save_checkpoint(out / rundir.CHECKPOINT, i, data, method_gen)
        log.info("iter %d/%d n=%d onestep_rmse=%s longterm_rmse=%s explore=%.3g "
                 "entropy=%.2f plan=%.1fs fit=%.1fs", i, n_iter, len(data),
                 _fmt(metrics["onestep_rmse"]), _fmt(metrics["longterm_rmse"]),
                 metrics["exploration_ratio"], entropy, times.get("plan", 0.0),
                 times.get("fit", 0.0))
        times = {}
    if logger.records:
        logger.hparams({"seed": int(cfg.seed), "method": cfg.method._target_,
                        "system": cfg.system._target_, "n_iter": n_iter},
                       {k: logger.records[-1][k] for k in ("onestep_rmse", "longterm_rmse",
                                                           "exploration_ratio")})


def _fmt(values: dict[str, float]) -> str:
    return "{" + ", ".join(f"{k}: {v:.3g}" for k, v in values.items()) + "}"


def _hydra_output_dir() -> Path:
    from hydra.core.hydra_config import HydraConfig

    return Path(HydraConfig.get().runtime.output_dir)
