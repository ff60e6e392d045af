"""The active-learning loop of Algorithms 1 and 2: resume, then iterate."""

from __future__ import annotations

import copy
import logging
import sys
import time
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any, NamedTuple

import numpy as np
import torch
from omegaconf import DictConfig
from threadpoolctl import threadpool_limits
from torch import Tensor
from tqdm import tqdm

from glx.build import build
from glx.data import Paths, Transitions, finite_prefix
from glx.errors import RunInterrupted
from glx.evaluation import Evaluator, entropy_sum, predicted_path, segment_info, target_info
from glx.evaluation.diagnostics import fit_record
from glx.methods.base import Method, Proposal, propose_or_fall_back
from glx.models.base import DynamicsModel
from glx.optim import batched_lbfgsb
from glx.outputs import (
    CHECKPOINT,
    DATA,
    MODEL,
    PATHS,
    PHASES,
    Record,
    RunDescription,
    RunDir,
    hydra_output_dir,
    load_checkpoint,
    save_checkpoint,
)
from glx.resuming import check_resume, resume_mode
from glx.runlog import RunLogger, config_hparams, peak_rss_mb, phase_timer
from glx.signals import Stop, stop_on_signals
from glx.systems.base import System
from glx.types import DTYPE

log = logging.getLogger(__name__)


def run(cfg: DictConfig, output_dir: str | Path | None = None) -> list[Record]:
    """Run one active-learning experiment; return the per-iteration records.

    Everything is checked before the run dir is touched (a refused run writes
    nothing); then the run writes its files (``glx.outputs``) under ``output_dir``
    (default: the Hydra run dir). ``resume=true|auto`` continues a checkpoint.
    SIGINT/SIGTERM end it after saving what it collected (``RunInterrupted``).
    ``cfg`` itself is left as it was: the run works on a copy.

    ``torch_threads`` caps torch's intra-op threads and, for the run, the BLAS
    libraries' threads (``thread_limits``): scipy's L-BFGS-B (the planner's and the
    fit's) makes thousands of tiny BLAS calls, and an idle-spinning OpenBLAS thread
    pool made each call ~100x slower (a 40-variable L-BFGS-B step: 6.7 ms with the
    default threads, 0.05 ms with one; the same numbers either way).
    """
    with thread_limits(cfg.get("torch_threads")):
        return _run(copy.deepcopy(cfg), output_dir)


@contextmanager
def thread_limits(threads: int | None) -> Iterator[None]:
    """Cap torch's intra-op threads and the BLAS libraries' threads (``None``: leave them).

    threadpoolctl caps only the libraries loaded so far, so scipy's own BLAS is loaded
    first (``scipy.optimize``, which the fit and the planner import on first use):
    with it left at its default threads, the same cart-pole Sepa run took 21.9 s in
    loop instead of 6.2 s (fit 11.4 s instead of 1.6 s).
    """
    import scipy.optimize  # noqa: F401

    if threads:
        torch.set_num_threads(int(threads))
    with threadpool_limits(limits=int(threads) if threads else None, user_api="blas"):
        yield


def _run(cfg: DictConfig, output_dir: str | Path | None) -> list[Record]:
    start_time = time.perf_counter()
    out = RunDir(output_dir if output_dir is not None else hydra_output_dir())
    resume_mode(cfg.resume)  # a bad value is refused before the build
    torch.manual_seed(int(cfg.seed))
    np.random.seed(int(cfg.seed) % 2**32)
    system, model, method, evaluator = build(cfg)
    # what the system worked out itself (estimated velocity limits) joins the config,
    # so config.yaml records it and a resumed launch compares equal
    for key, value in system.resolved_settings().items():
        cfg.system[key] = value
    resuming = check_resume(out, cfg)
    ckpt = load_checkpoint(out) if resuming else None
    out.path.mkdir(parents=True, exist_ok=True)
    log.info("run dir: %s (%s, %s, seed %d)", out.path, cfg.system_name, method.label,
             int(cfg.seed))
    out.write_config(cfg)
    description = RunDescription.of(system, method, cfg.system_name, int(cfg.n_iter))
    out.write_description(description)
    batched_lbfgsb()  # the optimiser's import, here rather than in the first fit's time
    data, model, method_gen = _start_or_restore(cfg, out, system, model, ckpt)
    done = 0 if ckpt is None else int(ckpt["iteration"])
    logger = RunLogger(out, keep_before=None if ckpt is None else done + 1,
                       hparams=config_hparams(cfg),
                       list_names={"lengthscale": _input_names(system, model)})
    # wall_s: seconds since run() began, added to what an earlier launch had spent
    earlier = logger.records[-1].wall_s if logger.records else None
    clock = _Clock(start_time, earlier or 0.0)
    paths = out.paths() if ckpt is not None else None
    paths = paths.keep_before(done + 1) if paths is not None else Paths()
    loop = _Loop(cfg, out, system, model, method, evaluator, data, method_gen, logger, clock,
                 paths)
    try:
        with stop_on_signals():
            loop.iterate(start=done + 1, fresh=ckpt is None)
    except Stop as stop:
        data.save(out / DATA)
        interrupted = RunInterrupted(stop.signum, loop.done or done, str(out.path))
        out.write_description(description.ended("interrupted", str(interrupted)))
        raise interrupted from None
    except Exception as err:
        out.write_description(description.ended("failed", f"{type(err).__name__}: {err}"))
        raise
    finally:
        logger.close()
    out.write_description(description.ended("complete"))
    n = len(logger.records)
    log.info("run dir: %s (%d iteration%s done)", out.path, n, "" if n == 1 else "s")
    return logger.records


def _input_names(system: System, model: DynamicsModel) -> list[str]:
    """The model's inputs by name: the GP state's it keeps, then the actions (``u``, or
    ``u0``, ``u1``, ...): the length-scales' order."""
    kept = [n for i, n in enumerate(system.feature_names) if i not in model.ignored_inputs]
    return kept + (["u"] if system.d_u == 1 else [f"u{k}" for k in range(system.d_u)])


def _start_or_restore(cfg: DictConfig, out: RunDir, system: System, model: DynamicsModel,
                      ckpt: dict[str, Any] | None
                      ) -> tuple[Transitions, DynamicsModel, torch.Generator]:
    """The data, the model and the method's generator a run starts its loop with.

    A fresh run collects D_init: one random rollout from x0, drawn from the seed
    alone, so every method of a seed shares it. A resumed run restores the data,
    the method's random state and the fitted model of its checkpoint.
    """
    init_seed, method_seed = np.random.SeedSequence(int(cfg.seed)).generate_state(2)
    method_gen = torch.Generator().manual_seed(int(method_seed))
    data = Transitions(system.d_x, system.d_u)
    if ckpt is not None:
        data.load_state_dict(ckpt["data"])
        method_gen.set_state(ckpt["method_generator"])
        model = DynamicsModel.from_saved(ckpt["model"], str(out / CHECKPOINT))
        log.info("resuming after iteration %d", ckpt["iteration"])
    else:
        actions = system.sample_actions(int(cfg.rollout_length),
                                        torch.Generator().manual_seed(int(init_seed)))
        states, actions, _ = finite_prefix(system.rollout(actions), actions)
        data.append(states, actions, 0)
        data.save(out / DATA)
    return data, model, method_gen


class _Clock(NamedTuple):
    start: float
    before: float

    def __call__(self) -> float:
        return self.before + time.perf_counter() - self.start


class _Loop(NamedTuple):
    cfg: DictConfig
    out: RunDir
    system: System
    model: DynamicsModel
    method: Method
    evaluator: Evaluator
    data: Transitions
    method_gen: torch.Generator
    logger: RunLogger
    clock: _Clock
    paths: Paths

    @property
    def done(self) -> int:
        return self.logger.records[-1].iteration if self.logger.records else 0

    def _fit(self) -> dict[str, Any]:
        s, d = self.system, self.data
        return fit_record(self.model.fit(s.features(d.x), d.u, s.features(d.x_next)), s)

    def _diagnose(self, proposal: Proposal, predicted: Tensor, states: Tensor) -> dict[str, Any]:
        """Where the plan said the system would go and where it went: the records'
        ``segment_*`` and ``target_*`` keys."""
        info: dict[str, Any] = {}
        if proposal.segment_start is not None:
            info.update(segment_info(self.system, self.model, proposal.segment_start,
                                     predicted, states))
        if proposal.target is not None:
            info.update(target_info(self.system, self.model, proposal.target, states))
        return info

    def _record_paths(self, i: int, proposal: Proposal, predicted: Tensor,
                      states: Tensor) -> None:
        """Iteration ``i``'s row of ``paths.npz``: executed, predicted and planned paths
        and the target, in box coordinates (NaN where the method has none)."""
        system, paths = self.system, self.paths
        nan = torch.full((1, len(system.box_names)), float("nan"), dtype=DTYPE)
        planned = (nan if proposal.planned is None
                   else system.box_of_features(proposal.planned.detach()))
        paths.iteration.append(i)
        paths.segment_start.append(-1 if proposal.segment_start is None
                                   else proposal.segment_start)
        paths.executed.append(system.to_box(states).numpy())
        paths.predicted.append(system.box_of_features(predicted).numpy())
        paths.planned.append(planned.numpy())
        paths.target.append((nan[0] if proposal.target is None
                             else system.to_box(proposal.target.detach())).numpy())
        paths.save(self.out / PATHS)

    def iterate(self, start: int, fresh: bool) -> None:
        """Iterations ``start..n_iter``: propose, execute, append, refit, evaluate, save."""
        cfg, system, model, method, data = (self.cfg, self.system, self.model, self.method,
                                            self.data)
        times: dict[str, float] = {}
        extra: dict[str, Any] = {}
        if fresh:  # the D_init fit (a resumed run restores its fitted model instead)
            with phase_timer(times, "fit"):
                extra["fit_init"] = self._fit()
        if fresh and cfg.eval_initial:
            self.logger.log(Record(iteration=0, n_samples=len(data),
                                   **self.evaluator(model, data.visited()), **extra,
                                   time=dict(times), wall_s=self.clock(),
                                   peak_rss_mb=peak_rss_mb()))
            times, extra = {}, {}  # reported by iteration 0
        f0 = system.features(system.x0)
        desc = f"{type(method).__name__} {cfg.system_name}"
        for i in tqdm(range(start, int(cfg.n_iter) + 1), desc=desc, unit="iter",
                      initial=start - 1, total=int(cfg.n_iter),
                      disable=not cfg.progress or not sys.stderr.isatty()):
            with phase_timer(times, "plan"):
                proposal, plan = propose_or_fall_back(method, model, system, self.method_gen)
            actions = system.clip(proposal.actions)
            with phase_timer(times, "execute"):
                states = system.rollout(actions)
            predicted, plan["entropy_planned"] = predicted_path(model, f0, actions)
            states, actions, execute = finite_prefix(states, actions)
            entropy = entropy_sum(model, system.features(states), actions)  # eq. 26
            plan.update(self._diagnose(proposal, predicted, states))
            self._record_paths(i, proposal, predicted, states)
            data.append(states, actions, i)
            data.save(self.out / DATA)  # collected data survive a failure below
            with phase_timer(times, "fit"):
                fit = self._fit()
            with phase_timer(times, "evaluate"):
                metrics = self.evaluator(model, data.visited())
            self.logger.log(Record(iteration=i, n_samples=len(data), **metrics,
                                   entropy_sum=entropy, plan=plan, execute=execute, fit=fit,
                                   **extra, time={k: times.get(k, 0.0) for k in PHASES},
                                   wall_s=self.clock(), peak_rss_mb=peak_rss_mb()))
            model.save(self.out / MODEL)
            save_checkpoint(self.out, {
                "iteration": i, "data": data.state_dict(), "model": model.saved_state(),
                "method_generator": self.method_gen.get_state()})
            times, extra = {}, {}
        self.logger.finish()
