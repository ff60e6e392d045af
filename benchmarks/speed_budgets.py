"""Shorter steering and cheaper fits, judged by what the model learns: the decision table.

    python benchmarks/speed_budgets.py --runs DIR [--seeds 500-509] [--jobs 2]
    python benchmarks/speed_budgets.py --runs DIR --report-only

Runs the study's systems (cart-pole, 3-link reacher) on seeds of their own with the
defaults (``base``) and with each variant of ``VARIANTS`` — fewer Levenberg-Marquardt
iterations, multiple-shooting steering (``planner.least_squares=ms``) at small budgets,
the fit's fresh starts dropped (``model.fit_warm_above=0``) — through
``python -m glx.study run`` (resumable), then writes
``benchmarks/results/speed_budgets.md``: per variant, system and method the median
in-loop, fit and plan seconds, the median over seeds of the final one-step and long-term
error ratio to the defaults' run of the same seed, the seeds where it is better, and the
dimensions worse at two-sided paired p < 0.05 without and with Holm's correction
(``glx.study.compare.before_after``); the full per-dimension tables follow.
"""

from __future__ import annotations

import argparse
import statistics
import subprocess
import sys
from pathlib import Path

from glx.study.compare import before_after
from glx.study.runs import complete_runs, runs_dir

ROOT = Path(__file__).resolve().parents[1]
SYSTEMS = ("cartpole", "reacher3")
#: name -> (methods, overrides); ``base`` is the defaults
VARIANTS = {
    "base": (("sepa", "iglob", "info", "random"), ()),
    "lm20": (("sepa", "iglob"), ("planner.lm_maxiter=20",)),
    "ms20": (("sepa", "iglob"), ("planner.least_squares=ms", "planner.ms_maxiter=20")),
    "ms20w": (("sepa", "iglob", "info", "random"),
              ("planner.least_squares=ms", "planner.ms_maxiter=20", "model.fit_warm_above=0")),
    "basew": (("sepa", "iglob", "info", "random"), ("model.fit_warm_above=0",)),
}


def run(out: Path, seeds: str, jobs: int) -> None:
    for name, (methods, overrides) in VARIANTS.items():
        cmd = [sys.executable, "-m", "glx.study", "run", *SYSTEMS, "--seeds", seeds,
               "--methods", *methods, "--results", str(out / name), "--only-runs",
               "--jobs", str(jobs), "--override", "progress=false", *overrides]
        subprocess.run(cmd, cwd=ROOT, check=False)


def _median(values) -> float:
    return statistics.median(values) if values else float("nan")


def summary(out: Path) -> list[str]:
    rows = ["| variant | system | method | seeds | in-loop s | fit s | plan s | one-step ÷ "
            "defaults (median) | long-term ÷ defaults | one-step better on | dims worse "
            "(p < 0.05) | after Holm |", "|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for system in SYSTEMS:
        base_runs = runs_dir(out / "base", system)
        for name, (methods, _) in VARIANTS.items():
            runs = runs_dir(out / name, system)
            for method in methods:
                a, b = complete_runs(base_runs, method), complete_runs(runs, method)
                seeds = sorted(set(a) & set(b))
                if not seeds:
                    continue
                t = {k: _median([sum(r.time.get(k, 0.0) for r in b[s]) for s in seeds])
                     for k in ("fit", "plan")}
                loop = _median([sum(r.in_loop_seconds for r in b[s]) for s in seeds])
                one = [b[s][-1].onestep_score / a[s][-1].onestep_score for s in seeds]
                long = [b[s][-1].longterm_score / a[s][-1].longterm_score for s in seeds]
                worse = ("–", "–")
                if name != "base":
                    _, w, wh = before_after(base_runs, runs, [method])
                    worse = (str(w), str(wh))
                rows.append(f"| {name} | {system} | {method} | {len(seeds)} | {loop:.2f} | "
                            f"{t['fit']:.2f} | {t['plan']:.2f} | {_median(one):.3f} | "
                            f"{_median(long):.3f} | {sum(x < 1 for x in one)} | {worse[0]} | "
                            f"{worse[1]} |")
    return rows


def details(out: Path) -> list[str]:
    lines = []
    for system in SYSTEMS:
        for name, (methods, _) in VARIANTS.items():
            if name == "base":
                continue
            body, w, wh = before_after(runs_dir(out / "base", system),
                                       runs_dir(out / name, system), list(methods))
            lines += [f"### {name} on {system}: {w} dimension(s) worse at p < 0.05, {wh} after "
                      "Holm", "", *body]
    return lines


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--runs", type=Path, required=True, help="where the runs go")
    parser.add_argument("--seeds", default="500-509")
    parser.add_argument("--jobs", type=int, default=2)
    parser.add_argument("--report-only", action="store_true")
    parser.add_argument("--results", type=Path,
                        default=ROOT / "benchmarks/results/speed_budgets.md")
    parser.add_argument("--intro", type=Path, default=None,
                        help="a markdown file of findings put above the tables")
    args = parser.parse_args()
    if not args.report_only:
        run(args.runs, args.seeds, args.jobs)
    intro = args.intro.read_text().rstrip().splitlines() if args.intro else []
    lines = ["# Shorter steering and cheaper fits, judged by accuracy", "",
             f"`python benchmarks/speed_budgets.py --runs {args.runs} --seeds {args.seeds}` "
             "(seeds of their own, two runs at a time on this 2-core machine). Scores: the "
             "record's onestep_score / longterm_score (RMSE over the evaluation's spread, "
             "mean over dimensions), each run divided by the defaults' run of its seed.", "",
             *intro, "", *summary(args.runs), "", "## Per dimension", "", *details(args.runs)]
    args.results.write_text("\n".join(lines) + "\n")
    print("\n".join(lines[: len(intro) + 40]))


if __name__ == "__main__":
    main()
