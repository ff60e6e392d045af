"""The iterations of Algorithms 1 and 2: plan, execute, append, refit, evaluate, save."""

from __future__ import annotations

import sys
import time
from typing import Any, NamedTuple

import torch
from omegaconf import DictConfig
from tqdm import tqdm

from glx.data import Paths, Transitions
from glx.evaluation import Evaluator, entropy_sum, fit_record, plan_diagnostics, predicted_path
from glx.execution import execute
from glx.methods.base import Method
from glx.models.base import DynamicsModel
from glx.outputs import DATA, MODEL, PATHS, PHASES, Record, RunDir, save_checkpoint
from glx.runlog import RunLogger, peak_rss_mb, phase_timer
from glx.signals import uninterrupted
from glx.systems.base import System


class Clock(NamedTuple):
    """Seconds since the run began (``start``, ``time.perf_counter``), plus ``before``:
    what earlier launches of a resumed run had spent (``Record.wall_s``)."""

    start: float
    before: float

    def __call__(self) -> float:
        return self.before + time.perf_counter() - self.start


class Loop(NamedTuple):
    """A run's parts as its iterations use them (``glx.run`` builds and restores them)."""

    cfg: DictConfig
    out: RunDir
    system: System
    model: DynamicsModel
    method: Method
    evaluator: Evaluator
    data: Transitions
    method_gen: torch.Generator
    logger: RunLogger
    clock: Clock
    trajectories: Paths

    @property
    def done(self) -> int:
        return self.logger.records[-1].iteration if self.logger.records else 0

    def _fit(self) -> dict[str, Any]:
        s, d = self.system, self.data
        return fit_record(self.model.fit(s.features(d.x), d.u, s.features(d.x_next)), s)

    def _explore(self, i: int, times: dict[str, float]) -> dict[str, Any]:
        """Iteration ``i``'s plan and rollout (``glx.execution``): appended to the data and
        the trajectories."""
        system, model = self.system, self.model
        run = execute(self.method, model, system, self.method_gen,
                      self.cfg.execution.replan_every)
        for phase, seconds in run.seconds.items():
            times[phase] = times.get(phase, 0.0) + seconds
        proposal, plan, states, actions = run.proposal, run.plan, run.states, run.actions
        f0 = system.features(system.x0)
        predicted, plan["entropy_planned"] = predicted_path(model, f0, actions)
        entropy = entropy_sum(model, system.features(states), actions)  # eq. 26
        plan.update(plan_diagnostics(system, model, predicted, states,
                                     proposal.segment_start, proposal.target))
        self.trajectories.add(
            i, executed=system.to_box(states), predicted=system.box_of_features(predicted),
            planned=None if proposal.planned is None else system.box_of_features(
                proposal.planned.detach()),
            target=None if proposal.target is None else system.to_box(proposal.target.detach()),
            segment_start=proposal.segment_start)
        for step, state, _, path in run.replans:
            self.trajectories.add_replan(i, step, system.to_box(state),
                                         system.box_of_features(path))
        self.trajectories.save(self.out / PATHS)
        self.data.append(states, actions, i)
        self.data.save(self.out / DATA)  # collected data survive a failure below
        return {"entropy_sum": entropy, "plan": plan,
                "execute": {"steps": len(actions), "stopped": run.stopped}}

    def iterate(self, start: int, fresh: bool) -> None:
        """Iterations ``start..n_iter``: propose, execute, append, refit, evaluate, save."""
        cfg, model, data = self.cfg, self.model, self.data
        times: dict[str, float] = {}
        extra: dict[str, Any] = {}
        if fresh:  # the D_init fit (a resumed run restores its fitted model instead)
            with phase_timer(times, "fit"):
                extra["fit_init"] = self._fit()
        if fresh and cfg.eval_initial:
            record = Record(iteration=0, n_samples=len(data),
                            **self.evaluator(model, data.visited(),
                                             (self.system.features(data.x), data.u)),
                            **extra, time=dict(times), wall_s=self.clock(),
                            peak_rss_mb=peak_rss_mb())
            with uninterrupted():
                self.logger.log(record)
            times, extra = {}, {}  # reported by iteration 0
        desc = f"{type(self.method).__name__} {cfg.system_name}"
        for i in tqdm(range(start, int(cfg.n_iter) + 1), desc=desc, unit="iter",
                      initial=start - 1, total=int(cfg.n_iter),
                      disable=not cfg.progress or not sys.stderr.isatty()):
            explored = self._explore(i, times)
            with phase_timer(times, "fit"):
                fit = self._fit()
            with phase_timer(times, "evaluate"):
                metrics = self.evaluator(model, data.visited(),
                                         (self.system.features(data.x), data.u))
            record = Record(iteration=i, n_samples=len(data), **metrics, **explored, fit=fit,
                            **extra, time={k: times.get(k, 0.0) for k in PHASES},
                            wall_s=self.clock(), peak_rss_mb=peak_rss_mb())
            with uninterrupted():  # the record, the model and the checkpoint: all or none
                self.logger.log(record)
                model.save(self.out / MODEL)
                save_checkpoint(self.out, {
                    "iteration": i, "data": data.state_dict(), "model": model.saved_state(),
                    "method_generator": self.method_gen.get_state()})
            times, extra = {}, {}
        with uninterrupted():  # its TensorBoard write, like every other
            self.logger.finish()
