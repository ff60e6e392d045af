"""What a model that has learnt nothing scores: the GP's prior mean as its prediction.

Far from its data a GP predicts its prior mean. glx's models put a zero-mean prior on
each RMS-scaled output (``glx.models.transforms``), so that mean is ``x' = 0`` with the
paper's targets and ``x' = x`` (persistence) with ``model.target=delta``. Scored by the
evaluator like any model, the two say whether a measure sees learning at all: a model
whose error is not below the better of them has learnt nothing that measure can see.

    python -m glx.evaluation.prior RUN_DIR/config.yaml OUT.json

writes the two priors' RMSEs under a run's evaluation settings (``write_prior``), as the
benchmark's board asks for each task (``glx.study.leaderboard.task_prior``).
"""

from __future__ import annotations

import json
import os
import sys
from pathlib import Path

import torch
from hydra.utils import instantiate
from omegaconf import DictConfig, OmegaConf
from torch import Tensor

from glx.config import evaluation_settings
from glx.evaluation.evaluator import Evaluator

#: the two prior means: name -> whether the prediction is the current GP state
PRIORS = {"x′ = 0": False, "x′ = x": True}


class PriorMean:
    """A model that has seen no data: it predicts its prior mean, 0 or (``persist``) the
    current GP state, with unit variance (no RMSE depends on it)."""

    def __init__(self, persist: bool) -> None:
        self.persist = persist

    def predict(self, f: Tensor, u: Tensor) -> tuple[Tensor, Tensor]:
        mean = f.clone() if self.persist else torch.zeros_like(f)
        return mean, torch.ones_like(f)


def prior_rmse(evaluator: Evaluator) -> dict[str, dict[str, dict[str, float]]]:
    """``{prior: {record family: {dimension: RMSE}}}`` of the two prior means, on the box
    (one-step, eq. 20; long-term, eq. 23) and, where the evaluator has them, the visited
    states (the record's ``reachable_*`` families)."""
    out = {}
    for name, persist in PRIORS.items():
        model = PriorMean(persist)
        rmse = {"onestep_rmse": evaluator.onestep(model)[0],
                "longterm_rmse": evaluator.longterm(model)[0]}
        if evaluator.reachable is not None:
            visited = evaluator.on_reachable(model)
            rmse.update({f: visited[f] for f in ("reachable_onestep_rmse",
                                                  "reachable_longterm_rmse")})
        out[name] = rmse
    return out


def run_evaluator(cfg: DictConfig) -> Evaluator:
    """The evaluator of a run's resolved config (its system built anew)."""
    return Evaluator(instantiate(cfg.system), **cfg.evaluation,
                     rollout_length=int(cfg.rollout_length))


def write_prior(config: Path, out: Path) -> None:
    """Score the priors under the evaluation settings of the run config ``config`` and
    write ``{"settings": evaluation_settings, "rmse": prior_rmse}`` to ``out`` (whole or
    not at all: through a temporary file)."""
    cfg = OmegaConf.load(config)
    text = json.dumps({"settings": evaluation_settings(cfg),
                       "rmse": prior_rmse(run_evaluator(cfg))}, indent=1) + "\n"
    tmp = out.with_name(out.name + ".tmp")
    tmp.write_text(text)
    os.replace(tmp, out)


if __name__ == "__main__":
    if len(sys.argv) != 3:
        sys.exit("usage: python -m glx.evaluation.prior RUN_CONFIG OUT_JSON")
    write_prior(Path(sys.argv[1]), Path(sys.argv[2]))
