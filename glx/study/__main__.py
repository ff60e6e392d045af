"""``python -m glx.study``: the study's runs, its docs, and paired before/after comparisons.

    python -m glx.study run [SYSTEM ...] [--seeds 0-19] [--methods sepa iglob ...]
                            [--setting delta|drop|closed] [--jobs 2] [--only-runs]
    python -m glx.study docs                      # results/comparison.md, docs/results.md
    python -m glx.study compare BEFORE_RUNS AFTER_RUNS --methods sepa glob iglob \\
                                --results FILE [--title TEXT]
    python -m glx.study models FIRST_RUNS SECOND_RUNS --method iglob --results FILE
    python -m glx.study bench [--suite default] [--tasks T ...] [--methods M ...]
                              [--set KEY=VALUE ...] [--jobs 2] [--launcher joblib|slurm]
                              [--cfg] [--only-runs | --only-board]

``run`` is resumable (a re-launch runs only the seeds not finished); it writes
``results/<system>/runs[_<setting>]/``, each system's report and, unless
``--only-runs``, the docs. ``bench`` runs a benchmark suite (``glx/study/suites/``:
tasks × methods × seeds, resumable the same way) and writes its leaderboard
(``docs/benchmark.md``, figures in ``results/bench/``, the README's ``bench`` block);
``--cfg`` prints the suite's settings after every ``--set`` and runs nothing. Every
mistake is one line (``glx.study: error: ...``, exit
status 2) before any work.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from glx.config import group_options
from glx.methods.catalog import method_names
from glx.study import bench, compare, leaderboard, paper, sweep
from glx.study.runs import SETTINGS, SYSTEMS
from glx.study.suite import load_suite


class _Parser(argparse.ArgumentParser):
    """argparse with glx's one-line errors."""

    def error(self, message: str) -> None:  # type: ignore[override]
        print(f"glx.study: error: {message}", file=sys.stderr)
        sys.exit(2)


def _parser() -> argparse.ArgumentParser:
    parser = _Parser(prog="python -m glx.study", description=__doc__.split("\n\n")[0])
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)
    run = sub.add_parser("run", help="run the study's cells still to run, then its reports")
    run.add_argument("systems", nargs="*", default=list(SYSTEMS),
                     help=f"systems (default: {' '.join(SYSTEMS)})")
    run.add_argument("--seeds", default="0-19", help="a range a-b or a list a,b,c")
    run.add_argument("--methods", nargs="+", default=method_names(),
                     help="methods (default: every conf/method/ option)")
    run.add_argument("--setting", choices=list(SETTINGS),
                     help="one of the study's settings (its own runs dir)")
    run.add_argument("--jobs", type=int, default=2, help="runs at a time (joblib)")
    run.add_argument("--override", nargs="*", default=[],
                     help="further overrides for every run")
    run.add_argument("--only-runs", action="store_true", help="no reports or docs")
    for p in (run, sub.add_parser("docs", help="write comparison.md and the docs' results")):
        p.add_argument("--results", type=Path, default=Path("results"))
        p.add_argument("--docs", type=Path, default=Path("docs/results.md"))
        p.add_argument("--readme", type=Path, default=Path("README.md"))
    cmp = sub.add_parser("compare", help="two sets of study runs of the same seeds, paired")
    cmp.add_argument("before", type=Path)
    cmp.add_argument("after", type=Path)
    cmp.add_argument("--methods", nargs="+", required=True)
    cmp.add_argument("--title", default="Accuracy before and after")
    cmp.add_argument("--results", type=Path, required=True,
                     help="the results file (appended to)")
    models = sub.add_parser("models", help="one method's runs with two models, paired")
    models.add_argument("first", type=Path)
    models.add_argument("second", type=Path)
    models.add_argument("--method", required=True)
    models.add_argument("--results", type=Path, required=True,
                        help="the results file (replaced)")
    board = sub.add_parser("bench", help="a benchmark suite's runs, then its leaderboard")
    board.add_argument("--suite", default="default",
                       help="a suite's name in glx/study/suites/ or a YAML path")
    board.add_argument("--tasks", nargs="+", help="only these tasks of the suite")
    board.add_argument("--methods", nargs="+",
                       help="these entries instead of the suite's (method or method+setting)")
    board.add_argument("--set", nargs="+", default=[], metavar="KEY=VALUE",
                       help="change the suite's settings (e.g. seeds=5 tasks.pendulum.seeds=3)")
    board.add_argument("--jobs", type=int, default=2, help="runs at a time (joblib)")
    board.add_argument("--launcher", default="joblib", choices=list(sweep.LAUNCHERS))
    board.add_argument("--cfg", action="store_true", help="print the suite and stop")
    only = board.add_mutually_exclusive_group()
    only.add_argument("--only-runs", action="store_true", help="no leaderboard")
    only.add_argument("--only-board", action="store_true",
                      help="the leaderboard from the runs there are, running none")
    board.add_argument("--results", type=Path, default=Path("results"))
    board.add_argument("--doc", type=Path, default=Path("docs/benchmark.md"))
    board.add_argument("--figures", type=Path, default=Path("results/bench"))
    board.add_argument("--readme", type=Path, default=Path("README.md"))
    return parser


def _check(parser: argparse.ArgumentParser, args: argparse.Namespace) -> None:
    """Every value named on the command line exists, before any work."""
    if args.command == "bench":
        if args.jobs < 1:
            parser.error(f"--jobs must be >= 1, got {args.jobs}")
        try:
            args.suite = load_suite(args.suite, args.set, args.tasks, args.methods,
                                    check=not (args.cfg or args.only_board))
        except ValueError as err:
            parser.error(str(err))
        return
    known = method_names()
    for m in getattr(args, "methods", None) or [getattr(args, "method", None)]:
        if m is not None and m not in known:
            parser.error(f"method {m!r}: no such method; one of {', '.join(known)}")
    systems = group_options("system")
    for s in getattr(args, "systems", []):
        if s not in systems:
            parser.error(f"system {s!r}: no such system; one of {', '.join(systems)}")
    for name in ("before", "after", "first", "second"):
        path = getattr(args, name, None)
        if path is not None and not path.is_dir():
            parser.error(f"{name} {str(path)!r} is no directory of run dirs")
    if args.command == "run":
        try:
            args.seeds = sweep.parse_seeds(args.seeds)
        except ValueError as err:
            parser.error(str(err))
        if args.jobs < 1:
            parser.error(f"--jobs must be >= 1, got {args.jobs}")


def main(argv: list[str] | None = None) -> int:
    parser = _parser()
    args = parser.parse_args(argv)
    _check(parser, args)
    if args.command == "run":
        failed = sweep.run_study(args.systems, args.methods, args.seeds, results=args.results,
                                 setting=args.setting, jobs=args.jobs, extra=args.override,
                                 reports=not args.only_runs)
        if not args.only_runs:
            paper.write_docs(args.results, args.docs, args.readme)
        return 1 if failed else 0
    if args.command == "bench":
        return _bench(args)
    if args.command == "docs":
        print("\n".join(paper.write_docs(args.results, args.docs, args.readme)))
    elif args.command == "compare":
        lines, worse, worse_holm = compare.before_after(args.before, args.after, args.methods)
        text = [f"## {args.title}", "",
                f"`python -m glx.study compare {args.before} {args.after} --methods "
                f"{' '.join(args.methods)}`: {worse} dimension(s) worse after at two-sided "
                f"Wilcoxon p < 0.05 with a higher median; {worse_holm} with Holm's correction "
                "over all the tests below.", "", *lines]
        args.results.parent.mkdir(parents=True, exist_ok=True)
        with args.results.open("a" if args.results.exists() else "w") as fh:
            fh.write("\n".join(text) + "\n")
        print("\n".join(text))
    else:
        text = ["# One model against another, paired over seeds", "",
                f"`python -m glx.study models {args.first} {args.second} --method "
                f"{args.method}` (lower scores are better).", "",
                *compare.model_pair(args.first, args.second, args.method)]
        args.results.write_text("\n".join(text) + "\n")
        print("\n".join(text))
    return 0


def _bench(args: argparse.Namespace) -> int:
    suite = args.suite
    if args.cfg:
        print(suite.yaml(), end="")
        print(f"# running: tasks {' '.join(t.name for t in suite.tasks)}; methods "
              f"{' '.join(e.name for e in suite.entries)}")
        return 0
    failed = 0 if args.only_board else sweep.run_bench(suite, args.results, args.jobs,
                                                        args.launcher)
    if not args.only_runs:
        board = leaderboard.leaderboard(suite, args.results)
        bench.write_leaderboard(board, args.doc, args.figures, args.readme)
        print("\n".join([*bench.headline(board, top=len(board.rank["score"])), "",
                         f"written: {args.doc}, {args.figures}/, {args.readme} (bench)"]))
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
