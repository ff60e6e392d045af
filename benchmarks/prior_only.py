"""What a model that has learnt nothing scores: the GP's prior mean as the prediction.

    python benchmarks/prior_only.py                      # every task with runs in results/
    python benchmarks/prior_only.py --tasks reacher2 pendulum --results results

Far from its data a GP predicts its prior mean: ``x' = 0`` with the paper's targets and
``x' = x`` with ``model.target=delta`` (``glx.evaluation.prior``). This script scores the
two with glx's own evaluator (the runs' evaluation settings and seeds), on the paper's box
and on the states the system visits, as error ÷ random (``glx.study.stats``: divided by
random actions' mean final RMSE per dimension over the task's complete runs, averaged over
the dimensions), beside the mean final error ÷ random of every method in each of the
task's run folders (``runs``, ``runs_delta``, ...). A method whose error is not below its
prior's has learnt nothing the measure can see. (The leaderboard states the same per task
from the areas, ``glx.study.leaderboard.task_prior``.) The priors' RMSEs are those the
board keeps in ``<results>/<task>/prior_mean.json`` (computed there first where it is
missing or was computed for other evaluation settings).
"""

from __future__ import annotations

import argparse
import statistics
from collections.abc import Mapping, Sequence
from pathlib import Path

from glx.methods.catalog import method_names
from glx.outputs import Record
from glx.study.leaderboard import MEASURES, random_base, task_prior_rmse
from glx.study.runs import complete_runs
from glx.study.stats import error_ratio
from glx.study.suite import Task


def final(runs: Mapping[int, Sequence[Record]], family: str) -> dict[int, dict[str, float]]:
    """``{seed: final RMSE per dimension}`` of the complete runs (``complete_runs``) that
    record ``family``."""
    out = {s: getattr(r[-1], family) for s, r in runs.items()}
    return {s: v for s, v in out.items() if v}


def task_table(results: Path, task: str) -> list[str]:
    runs = results / task / "runs"
    rnd = complete_runs(runs, "random")
    # the task by its name alone: that is all the kept priors' file is found by
    priors = task_prior_rmse(results, Task(task, (), ()), next(iter(rnd)))
    # the board's denominators: per record family, random's mean final RMSE per dimension
    base = {MEASURES[m]: b for m, b in random_base(rnd).items()}

    def cells(rmse: dict[str, dict[str, float]]) -> str:
        return " | ".join(f"{error_ratio(rmse[f], base[f]):.3g}" if rmse.get(f) and f in base
                          else "–" for f in MEASURES.values())

    lines = [f"### {task}", "", "| prediction | seeds | " + " | ".join(MEASURES) + " |",
             "|---|---|" + "---|" * len(MEASURES)]
    for prior, rmse in priors.items():
        lines.append(f"| prior mean, {prior} | – | {cells(rmse)} |")
    for folder in sorted((results / task).glob("runs*")):
        setting = folder.name.partition("_")[2]
        for method in method_names():
            done = complete_runs(folder, method)  # read once for every measure
            per = {f: final(done, f) for f in MEASURES.values()}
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
                                 if complete_runs(p, "random"))
    for task in tasks:
        print("\n".join(task_table(args.results, task)), flush=True)


if __name__ == "__main__":
    main()
