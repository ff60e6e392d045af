"""The active-learning loop of Algorithms 1 and 2 (DESIGN.md, "The loop")."""

from __future__ import annotations

import json
import logging
import resource
import time
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import numpy as np
import torch
from hydra.errors import InstantiationException
from hydra.utils import instantiate
from omegaconf import DictConfig, OmegaConf
from torch import Tensor
from tqdm import tqdm

from glx.evaluation import Evaluator, gaussian_entropy
from glx.logging import RunLogger, read_metrics
from glx.methods.base import Method
from glx.models.base import DynamicsModel, model_kwargs
from glx.planning.objectives import trajectory_entropy
from glx.systems.base import DTYPE, System

log = logging.getLogger(__name__)


@contextmanager
def _timer(times: dict[str, float], phase: str):
    start = time.perf_counter()
    yield
    times[phase] = times.get(phase, 0.0) + time.perf_counter() - start


def _peak_rss_mb() -> float:
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0


def _seeds(seed: int) -> tuple[int, int]:
    """Independent seeds for the initial data and for the method, from ``seed``."""
    init, method = np.random.SeedSequence(seed).generate_state(2)
    return int(init), int(method)


def _make(cfg: DictConfig, key: str, **kwargs: Any) -> Any:
    """``instantiate(cfg[key])``, re-raising a component's own ``ValueError`` unwrapped."""
    try:
        return instantiate(cfg[key], **kwargs)
    except InstantiationException as err:
        if isinstance(err.__cause__, ValueError):
            raise ValueError(f"{key} ({cfg[key]._target_}): {err.__cause__}") from None
        raise


def build(cfg: DictConfig) -> tuple[System, DynamicsModel, Method, Evaluator]:
    """Instantiate the run's components from ``cfg`` and check them before any work."""
    for key in ("n_iter", "rollout_length"):
        if int(cfg[key]) < 1:
            raise ValueError(f"{key} must be a positive integer, got {cfg[key]}")
    system: System = _make(cfg, "system")
    model: DynamicsModel = _make(cfg, "model", **model_kwargs(system))
    planner = _make(cfg, "planner") if "planner" in cfg else None
    method: Method = _make(cfg, "method", planner=planner)
    if method.n_actions != int(cfg.rollout_length):
        raise ValueError(
            f"method {cfg.method._target_} executes {method.n_actions} actions per "
            f"iteration but every method on this system must execute rollout_length="
            f"{cfg.rollout_length} (Table 1); check the method's horizons")
    evaluator = Evaluator(system, **cfg.evaluation)
    return system, model, method, evaluator


class _Data:
    """All transitions collected so far, in system coordinates, with their iteration."""

    def __init__(self, d_x: int, d_u: int) -> None:
        self.x = torch.empty(0, d_x, dtype=DTYPE)
        self.u = torch.empty(0, d_u, dtype=DTYPE)
        self.x_next = torch.empty(0, d_x, dtype=DTYPE)
        self.iteration = torch.empty(0, dtype=torch.long)

    def append(self, states: Tensor, actions: Tensor, iteration: int) -> None:
        self.x = torch.cat([self.x, states[:-1]])
        self.u = torch.cat([self.u, actions])
        self.x_next = torch.cat([self.x_next, states[1:]])
        self.iteration = torch.cat(
            [self.iteration, torch.full((len(actions),), iteration, dtype=torch.long)])

    def visited(self) -> Tensor:
        return torch.cat([self.x[:1], self.x_next]) if len(self.x) else self.x

    def state(self) -> dict[str, Tensor]:
        return {"x": self.x, "u": self.u, "x_next": self.x_next, "iteration": self.iteration}

    def load(self, state: dict[str, Tensor]) -> None:
        self.x, self.u = state["x"], state["u"]
        self.x_next, self.iteration = state["x_next"], state["iteration"]

    def save_npz(self, path: Path) -> None:
        np.savez(path, **{k: v.numpy() for k, v in self.state().items()})


def _fit(model: DynamicsModel, system: System, data: _Data) -> None:
    model.fit(system.features(data.x), data.u, system.features(data.x_next))


def entropy_sum(model: DynamicsModel, f: Tensor, actions: Tensor) -> float:
    """Sum of differential entropies along a trajectory (eq. 26, with eq. 8).

    Args:
        f: the trajectory's GP states, `(H+1) x d_f` (the last one is not scored).
        actions: `H x d_u`.
    """
    with torch.no_grad():
        _, var = model.predict(f[:-1], actions)
        return float(gaussian_entropy(var).sum())


def _target_info(system: System, target: Tensor, states: Tensor, scale: Tensor) -> dict:
    """Where the target is and how close the executed trajectory came to it.

    The distance is Euclidean in GP-state coordinates divided by ``scale`` (half the
    range over the evaluation box); dimensions with ``scale = inf`` do not count.
    """
    q = system.to_box(target)
    width = system.box_high - system.box_low
    on_boundary = ((q - system.box_low).abs() < 1e-6 * width) | (
        (system.box_high - q).abs() < 1e-6 * width)
    dist = ((system.features(states) - system.features(target)) / scale).norm(dim=-1)
    return {"target": {n: float(v) for n, v in zip(system.box_names, q, strict=True)},
            "target_on_boundary": bool(on_boundary.any()),
            "target_boundary_dims": [n for n, b in zip(system.box_names, on_boundary,
                                                       strict=True) if b],
            "target_closest_distance": float(dist.min()),
            "target_closest_step": int(dist.argmin())}


def run(cfg: DictConfig, output_dir: str | Path | None = None) -> list[dict[str, Any]]:
    """Run one active-learning experiment; return the per-iteration records.

    Writes ``metrics.jsonl``, ``tb/``, ``data.npz``, ``model.pt`` and
    ``checkpoint.pt`` under ``output_dir`` (default: the Hydra run dir). With
    ``resume=true`` a run continues from its last completed iteration.
    """
    out = Path(output_dir) if output_dir is not None else _hydra_output_dir()
    out.mkdir(parents=True, exist_ok=True)
    torch.manual_seed(int(cfg.seed))
    np.random.seed(int(cfg.seed) % 2**32)
    if cfg.get("torch_threads"):
        torch.set_num_threads(int(cfg.torch_threads))
    system, model, method, evaluator = build(cfg)
    OmegaConf.save(cfg, out / "config.yaml", resolve=True)
    init_seed, method_seed = _seeds(int(cfg.seed))
    method_gen = torch.Generator().manual_seed(method_seed)
    data = _Data(system.d_x, system.d_u)
    ckpt_path = out / "checkpoint.pt"
    start, records = 1, []
    resume = bool(cfg.get("resume", False)) and ckpt_path.exists()
    logger = RunLogger(out, resume=resume)
    if resume:
        ckpt = torch.load(ckpt_path, weights_only=True)
        data.load(ckpt["data"])
        method_gen.set_state(ckpt["method_generator"])
        start = int(ckpt["iteration"]) + 1
        records = [r for r in read_metrics(logger.metrics_path) if r["iteration"] < start]
        logger.metrics_path.write_text("".join(json.dumps(r) + "\n" for r in records))
        log.info("resuming %s after iteration %d", out, start - 1)
    else:
        if cfg.get("resume", False):
            log.info("resume=true but %s has no checkpoint: starting afresh", out)
        # D_init: one random rollout from x0, shared by all methods of a seed.
        init_gen = torch.Generator().manual_seed(init_seed)
        actions = system.sample_actions(int(cfg.rollout_length), init_gen)
        data.append(system.rollout(actions), actions, 0)
        data.save_npz(out / "data.npz")
    fit_time: dict[str, float] = {}
    with _timer(fit_time, "fit"):
        _fit(model, system, data)
    lo, hi = system.feature_bounds()
    scale = (hi - lo) / 2
    scale[list(model.ignored_inputs)] = float("inf")  # the target says nothing there
    if not resume and cfg.get("eval_initial", False):
        record = {"iteration": 0, "n_samples": len(data.u), **evaluator(model, data.visited()),
                  "time": dict(fit_time), "peak_rss_mb": _peak_rss_mb()}
        records.append(record)
        logger.log(record)
        fit_time = {}  # already reported by iteration 0

    n_iter = int(cfg.n_iter)
    bar = tqdm(range(start, n_iter + 1), desc=type(method).__name__, unit="iter",
               initial=start - 1, total=n_iter, disable=not cfg.get("progress", True))
    for i in bar:
        times = dict(fit_time) if i == start else {}
        with _timer(times, "plan"):
            proposal = method.propose(model, system, method_gen)
        if proposal.actions.shape != (method.n_actions, system.d_u):
            raise RuntimeError(f"{type(method).__name__} proposed actions of shape "
                               f"{tuple(proposal.actions.shape)}, expected "
                               f"({method.n_actions}, {system.d_u})")
        actions = system.clip(proposal.actions)
        with _timer(times, "execute"):
            states = system.rollout(actions)
        plan_info: dict[str, Any] = dict(proposal.info)
        with torch.no_grad():  # eq. 26 along the planned mean trajectory (eq. 15)
            plan_info["entropy_planned"] = float(trajectory_entropy(
                model, system.features(system.x0)[None], actions[None])[0])
        entropy = entropy_sum(model, system.features(states), actions)
        if proposal.target is not None:
            plan_info.update(_target_info(system, proposal.target, states, scale))
        data.append(states, actions, i)
        data.save_npz(out / "data.npz")  # collected data survive a failure below
        with _timer(times, "fit"):
            _fit(model, system, data)
        with _timer(times, "evaluate"):
            metrics = evaluator(model, data.visited())
        record = {"iteration": i, "n_samples": len(data.u), **metrics,
                  "entropy_sum": entropy, "plan": plan_info,
                  "time": {k: times.get(k, 0.0) for k in ("fit", "plan", "execute",
                                                          "evaluate")},
                  "peak_rss_mb": _peak_rss_mb()}
        records.append(record)
        logger.log(record)
        model.save(out / "model.pt")
        torch.save({"iteration": i, "data": data.state(),
                    "method_generator": method_gen.get_state()}, ckpt_path)
        log.info("iter %d/%d n=%d onestep_rmse=%s longterm_rmse=%s explore=%.3g "
                 "entropy=%.2f plan=%.1fs fit=%.1fs", i, n_iter, len(data.u),
                 _fmt(metrics["onestep_rmse"]), _fmt(metrics["longterm_rmse"]),
                 metrics["exploration_ratio"], entropy, times.get("plan", 0.0),
                 times.get("fit", 0.0))
    if records:
        logger.hparams({"seed": int(cfg.seed), "method": cfg.method._target_,
                        "system": cfg.system._target_, "n_iter": n_iter},
                       {k: records[-1][k] for k in ("onestep_rmse", "longterm_rmse",
                                                    "exploration_ratio")})
    logger.close()
    return records


def _fmt(values: dict[str, float]) -> str:
    return "{" + ", ".join(f"{k}: {v:.3g}" for k, v in values.items()) + "}"


def _hydra_output_dir() -> Path:
    from hydra.core.hydra_config import HydraConfig

    return Path(HydraConfig.get().runtime.output_dir)
