"""What a model that has learnt nothing scores: the GP's prior mean as the prediction.

    python benchmarks/prior_only.py                      # every task with runs in results/
    python benchmarks/prior_only.py --tasks reacher2 pendulum --results results

Far from its data a GP predicts its prior mean. glx's models have a zero-mean prior on
each (RMS-scaled) output, so that mean is ``x_{t+1} = 0`` with the paper's targets and
``x_{t+1} = x_t`` with ``model.target=delta``. This script scores those two predictions
with glx's own evaluator (``glx.evaluation.Evaluator``, the run's evaluation settings and
seeds), on the paper's box and on the states the system visits, and prints them as error
÷ random (``glx.study.stats``: divided by random actions' mean final RMSE per dimension
over the committed runs, averaged over the dimensions) beside every study method's mean
final error ÷ random, with either model. A method whose error sits at its prior's level
has learnt nothing the measure can see.
"""

from __future__ import annotations

import argparse
import statistics
from pathlib import Path

import torch
from hydra.utils import instantiate
from omegaconf import OmegaConf
from torch import Tensor

from glx.evaluation import Evaluator
from glx.methods.catalog import method_names
from glx.outputs import CONFIG
from glx.study.runs import complete_runs, run_name
from glx.study.stats import error_ratio, random_baseline

#: the four measures: column -> the record's family of final RMSEs
MEASURES = {"one-step": "onestep_rmse", "long-term": "longterm_rmse",
            "visited one-step": "reachable_onestep_rmse",
            "visited long-term": "reachable_longterm_rmse"}


class PriorMean:
    """A model that has seen no data: its prediction is the prior mean (0, or with
    ``delta`` the current GP state), its variance 1 (unused by the RMSE)."""

    def __init__(self, delta: bool) -> None:
        self.delta = delta

    def predict(self, f: Tensor, u: Tensor) -> tuple[Tensor, Tensor]:
        mean = f.clone() if self.delta else torch.zeros_like(f)
        return mean, torch.ones_like(f)


def prior_rmse(evaluator: Evaluator, delta: bool) -> dict[str, dict[str, float]]:
    """The prior mean's RMSE per dimension on each measure's samples."""
    model = PriorMean(delta)
    out = {"onestep_rmse": evaluator.onestep(model)[0],
           "longterm_rmse": evaluator.longterm(model)[0]}
    if evaluator.reachable is not None:  # runs older than the visited states' measure
        visited = evaluator.on_reachable(model)
        out.update({f: visited[f] for f in ("reachable_onestep_rmse",
                                            "reachable_longterm_rmse")})
    return out


def final(runs: Path, method: str, family: str) -> dict[int, dict[str, float]]:
    """``{seed: final RMSE per dimension}`` of the complete runs that record ``family``."""
    out = {s: getattr(r[-1], family) for s, r in complete_runs(runs, method).items()}
    return {s: v for s, v in out.items() if v}


def task_table(results: Path, task: str) -> list[str]:
    runs = results / task / "runs"
    cfg = OmegaConf.load(runs / run_name("random", 0) / CONFIG)
    evaluator = Evaluator(instantiate(cfg.system), **cfg.evaluation,
                          rollout_length=int(cfg.rollout_length))
    randoms = {f: final(runs, "random", f) for f in MEASURES.values()}
    base = {f: random_baseline(r) if r else None for f, r in randoms.items()}

    def cells(rmse: dict[str, dict[str, float]]) -> str:
        return " | ".join(f"{error_ratio(rmse[f], base[f]):.3g}" if rmse.get(f) and base[f]
                          else "–" for f in MEASURES.values())

    lines = [f"### {task}", "", "| prediction | seeds | " + " | ".join(MEASURES) + " |",
             "|---|---|" + "---|" * len(MEASURES)]
    for delta, name in ((False, "prior mean, paper's targets (x' = 0)"),
                        (True, "prior mean, delta targets (x' = x)")):
        lines.append(f"| {name} | – | {cells(prior_rmse(evaluator, delta))} |")
    for folder in sorted((results / task).glob("runs*")):
        setting = folder.name.partition("_")[2]
        for method in method_names():
            per = {f: final(folder, method, f) for f in MEASURES.values()}
            if not per["onestep_rmse"]:
                continue
            mean = {f: {d: statistics.fmean(v[d] for v in seeds.values())
                        for d in next(iter(seeds.values()))} if seeds else {}
                    for f, seeds in per.items()}
            # error ÷ random is linear in the RMSE: that of the mean over seeds is the mean
            name = f"{method}+{setting}" if setting else method
            lines.append(f"| {name} | {len(per['onestep_rmse'])} | {cells(mean)} |")
    return [*lines, ""]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--tasks", nargs="+", help="default: every results/<task>/runs")
    parser.add_argument("--results", type=Path, default=Path("results"))
    args = parser.parse_args()
    tasks = args.tasks or sorted(p.parent.name for p in args.results.glob("*/runs")
                                 if (p / run_name("random", 0) / CONFIG).is_file())
    for task in tasks:
        print("\n".join(task_table(args.results, task)), flush=True)


if __name__ == "__main__":
    main()
