"""What a model that has learnt nothing scores: the GP's prior mean as the prediction.

    python benchmarks/prior_only.py                      # every task with runs in results/
                                                         # (the summary, then each task's table)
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


#: the run folders' settings whose entries have the default model (open and closed loop):
#: the summary compares only these with the priors (delta targets have a prior of their own)
DEFAULT_MODEL = ("", "closed")
PRIOR = "prior mean, "  # the prior means' rows: PRIOR + "x′ = 0" or "x′ = x"
#: one task's rows: ``{row: (seeds or None for a prior, {measure: error ÷ random or None})}``
Rows = Mapping[str, tuple[int | None, Mapping[str, float | None]]]


def task_rows(results: Path, task: str) -> Rows:
    """``{row: (seeds, {measure: error ÷ random})}``: the two prior means (seeds ``None``),
    then every method of every run folder (``<method>+<setting>`` outside ``runs``);
    ``{}`` without complete random runs (the denominators)."""
    rnd = complete_runs(results / task / "runs", "random")
    if not rnd:
        return {}
    # the task by its name alone: that is all the kept priors' file is found by
    priors = task_prior_rmse(results, Task(task, (), ()), next(iter(rnd)))
    # the board's denominators: per record family, random's mean final RMSE per dimension
    base = {MEASURES[m]: b for m, b in random_base(rnd).items()}

    def ratios(rmse: Mapping[str, Mapping[str, float]]) -> dict[str, float | None]:
        return {m: error_ratio(rmse[f], base[f]) if rmse.get(f) and f in base else None
                for m, f in MEASURES.items()}

    rows = {PRIOR + prior: (None, ratios(rmse)) for prior, rmse in priors.items()}
    for folder in sorted((results / task).glob("runs*")):
        setting = folder.name.partition("_")[2]
        for method in method_names():
            # read once for every measure (random's runs in ``runs`` already are)
            done = rnd if (setting, method) == ("", "random") else complete_runs(folder, method)
            per = {f: final(done, f) for f in MEASURES.values()}
            if not per["onestep_rmse"]:
                continue
            mean = {f: {d: statistics.fmean(v[d] for v in seeds.values())
                        for d in next(iter(seeds.values()))} if seeds else {}
                    for f, seeds in per.items()}
            # error ÷ random is linear in the RMSE: that of the mean over seeds is the mean
            name = f"{method}+{setting}" if setting else method
            rows[name] = (len(per["onestep_rmse"]), ratios(mean))
    return rows


def task_table(task: str, rows: Rows) -> list[str]:
    """One task's table of ``task_rows``."""
    lines = [f"### {task}", "", "| prediction | seeds | " + " | ".join(MEASURES) + " |",
             "|---|---|" + "---|" * len(MEASURES)]
    for name, (seeds, ratio) in rows.items():
        cells = " | ".join("–" if v is None else f"{v:.3g}" for v in ratio.values())
        lines.append(f"| {name} | {'–' if seeds is None else seeds} | {cells} |")
    return [*lines, ""]


def summary(tables: Mapping[str, Rows]) -> list[str]:
    """Per task and measure: the better prior mean, the best entry of the default model
    (``DEFAULT_MODEL``; random actions left out: they are 1 by construction) and how many
    such entries are below the better prior."""
    lines = ["| task | measure | the better prior mean | the best entry | entries below it |",
             "|---|---|---|---|---|"]
    for task, rows in tables.items():
        for m in MEASURES:
            prior = {name.removeprefix(PRIOR): ratio[m] for name, (_, ratio) in rows.items()
                     if name.startswith(PRIOR) and ratio[m] is not None}
            entries = {name: ratio[m] for name, (_, ratio) in rows.items()
                       if not name.startswith(PRIOR) and name != "random"
                       and name.partition("+")[2] in DEFAULT_MODEL and ratio[m] is not None}
            if not prior or not entries:
                continue
            which = min(prior, key=prior.get)
            best = min(entries, key=entries.get)
            below = sum(v < prior[which] for v in entries.values())
            lines.append(f"| {task} | {m} | {prior[which]:.3g} ({which}) | "
                         f"{entries[best]:.3g} ({best}) | {below} of {len(entries)} |")
    return [*lines, ""]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--tasks", nargs="+", help="default: every results/<task>/runs")
    parser.add_argument("--results", type=Path, default=Path("results"))
    args = parser.parse_args()
    known = sorted(p.parent.name for p in args.results.glob("*/runs"))
    unknown = sorted(set(args.tasks or ()) - set(known))
    if unknown:
        parser.error(f"no runs in {args.results} for {', '.join(unknown)}; "
                     f"tasks with runs: {', '.join(known)}")
    tables = {t: rows for t in args.tasks or known if (rows := task_rows(args.results, t))}
    print("\n".join(summary(tables)), flush=True)
    for task, rows in tables.items():
        print("\n".join(task_table(task, rows)), flush=True)


if __name__ == "__main__":
    main()
