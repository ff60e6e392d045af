"""One active-learning run: check and build everything, start or resume, iterate
(``glx.loop``), and end as complete, interrupted or failed."""

from __future__ import annotations

import copy
import logging
import time
from pathlib import Path
from typing import Any

import numpy as np
import torch
from omegaconf import DictConfig

from glx.build import build
from glx.data import Paths, Transitions, finite_prefix
from glx.errors import RunInterrupted
from glx.loop import Clock, Loop
from glx.models.base import DynamicsModel
from glx.optim import batched_lbfgsb
from glx.outputs import (
    CHECKPOINT,
    DATA,
    Record,
    RunDescription,
    RunDir,
    hydra_output_dir,
    load_checkpoint,
)
from glx.provenance import this_launch
from glx.resuming import check_resume, resume_mode
from glx.runlog import RunLogger, config_hparams
from glx.signals import Stop, stop_on_signals
from glx.systems.base import System
from glx.threads import thread_limits

log = logging.getLogger(__name__)


def run(cfg: DictConfig, output_dir: str | Path | None = None) -> list[Record]:
    """Run one active-learning experiment; return the per-iteration records.

    Everything is checked before the run dir is touched (a refused run writes
    nothing); then the run writes its files (``glx.outputs``) under ``output_dir``
    (default: the Hydra run dir). ``resume=true|auto`` continues a checkpoint.
    SIGINT/SIGTERM end it after saving what it collected (``RunInterrupted``); any
    other exception ends it as ``failed`` in ``run.json``, its data kept, and propagates.
    ``cfg`` itself is left as it was: the run works on a copy. ``torch_threads`` caps
    torch's and the BLAS libraries' threads for the run (``glx.threads.thread_limits``).
    """
    with thread_limits(cfg.get("torch_threads")):
        return _run(copy.deepcopy(cfg), output_dir)


def _run(cfg: DictConfig, output_dir: str | Path | None) -> list[Record]:
    start_time = time.perf_counter()
    out = RunDir(output_dir if output_dir is not None else hydra_output_dir())
    resume_mode(cfg.resume)  # a bad value is refused before the build
    torch.manual_seed(int(cfg.seed))
    np.random.seed(int(cfg.seed) % 2**32)
    system, model, method, evaluator = build(cfg)
    # what the system and the method worked out themselves (estimated velocity limits,
    # derived horizons) joins the config, so config.yaml records it and a resumed launch
    # compares equal
    for group, part in (("system", system), ("method", method)):
        for key, value in part.resolved_settings().items():
            cfg[group][key] = value
    resuming = check_resume(out, cfg)
    ckpt = load_checkpoint(out) if resuming else None
    out.path.mkdir(parents=True, exist_ok=True)
    log.info("run dir: %s (%s, %s, seed %d)", out.path, cfg.system_name, method.label,
             int(cfg.seed))
    out.write_config(cfg)
    before = out.description() if ckpt is not None else None
    launches = [*(before.launches if before is not None else []),
                this_launch(0 if ckpt is None else int(ckpt["iteration"]))]
    description = RunDescription.of(system, method, cfg.system_name, int(cfg.n_iter),
                                    launches)
    out.write_description(description)
    batched_lbfgsb()  # the optimiser's import, here rather than in the first fit's time
    data, model, method_gen = _start_or_restore(cfg, out, system, model, ckpt)
    done = 0 if ckpt is None else int(ckpt["iteration"])
    logger = RunLogger(out, keep_before=None if ckpt is None else done + 1,
                       hparams=config_hparams(cfg), list_names={
                           "lengthscale": model.input_names(system.feature_names, system.d_u)})
    # wall_s: seconds since run() began, added to what an earlier launch had spent
    earlier = logger.records[-1].wall_s if logger.records else None
    trajectories = out.trajectories() if ckpt is not None else None
    loop = Loop(cfg, out, system, model, method, evaluator, data, method_gen, logger,
                Clock(start_time, earlier or 0.0),
                 trajectories.keep_before(done + 1) if trajectories is not None else Paths())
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
