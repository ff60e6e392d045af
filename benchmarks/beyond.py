"""The study beyond the paper: the new methods against the paper's, and the ablations.

For ``benchmarks/results_readme.py``: comparison.md's "Beyond the paper" part and the
README's section of that name. Scores and paired tests as in ``benchmarks/scoring.py``.
"""

from __future__ import annotations

import statistics
from pathlib import Path

from scoring import (
    ABLATIONS,
    ALPHA,
    ERROR_COLUMNS,
    FAMILIES,
    NEW,
    PAPER,
    SYSTEMS,
    baseline,
    cell,
    group_finals,
    group_scores,
    paired,
)

from glx.report import Group, load_sweep

#: comparison.md's words on this part
EXPLAINED = ("Errors ÷ random as in the study's comparison above, on the default model's scale: "
             "the mean over GP-state dimensions of the final RMSE divided by random "
             "actions' mean final RMSE with the default model (1 = random actions with the "
             "paper's model). Paired tests: one-sided Wilcoxon signed-rank over the seeds "
             "both have; \"better by\" is the median over seeds of how much the first "
             "method is better, positive for every measure.")


def exploration(groups: dict[str, Group]) -> dict[str, dict[int, float]]:
    return {m: g.final("exploration_ratio") for m, g in groups.items()}


def by_method(runs: Path, system: str) -> dict[str, Group]:
    """The study's groups of one runs dir, one per method (its label)."""
    if not runs.is_dir():
        return {}
    sweep = load_sweep(runs)
    return {g.method: g for g in sweep.groups.get(system, [])}


def table(groups: dict[str, Group], base: dict[str, dict[str, float]], methods: list[str]
          ) -> tuple[list[str], dict[str, dict[str, dict[int, float]]]]:
    """Markdown rows of scores and exploration; and the per-seed tables behind them."""
    t = {"one-step": group_scores(groups, "onestep_rmse", base["onestep_rmse"]),
         "long-term": group_scores(groups, "longterm_rmse", base["longterm_rmse"]),
         "exploration": exploration(groups)}
    rows = [f"| method | seeds | {ERROR_COLUMNS} | exploration ratio |",
            "|---|---|---|---|---|"]
    rows += [f"| {m} | {len(t['one-step'][m])} | {cell(t['one-step'][m])} | "
             f"{cell(t['long-term'][m])} | {cell(t['exploration'][m])} |"
             for m in methods if m in groups]
    return rows, t


def tests(t: dict[str, dict[str, dict[int, float]]], new: list[str], others: list[str]
          ) -> tuple[list[str], dict[tuple[str, str, str], tuple[float, float]]]:
    """Each new method against each other method on each measure."""
    rows = ["| method | against | measure | seeds | better by (median) | p (one-sided) | "
            "holds |", "|---|---|---|---|---|---|---|"]
    out = {}
    for m in new:
        for o in others:
            if m not in t["one-step"] or o not in t["one-step"]:
                continue
            for measure, table_ in t.items():
                test = paired(table_[m], table_[o], measure != "exploration")
                out[(m, o, measure)] = (test.better_by, test.p)
                rows.append(f"| {m} | {o} | {measure} | {test.seeds} | {test.better_by:+.3g} "
                            f"| {test.p:.2g} | {'yes' if test.p < ALPHA else 'no'} |")
    return rows, out


def aim(new: list[str], results: dict[str, dict[tuple[str, str, str], tuple[float, float]]]
        ) -> list[str]:
    """Does one method beat each of the paper's four on one-step and long-term everywhere?"""
    lines = []
    for m in new:
        misses = [f"{o} on {measure} ({system}, p = {p:.2g})"
                  for system, res in results.items() for o in PAPER
                  for measure in ("one-step", "long-term")
                  if (m, o, measure) in res for _, p in [res[(m, o, measure)]] if p >= ALPHA]
        checked = sum((m, o, ms) in res for res in results.values() for o in PAPER
                      for ms in ("one-step", "long-term"))
        lines.append(f"* **{m}**: beats the paper's method at p < {ALPHA} in "
                     f"{checked - len(misses)} of {checked} comparisons"
                     + (f"; not shown against {'; '.join(misses)}." if misses else
                        ": the aim holds."))
    return lines


def _best(t: dict[str, dict[int, float]], methods: list[str]) -> str:
    ranked = sorted((m for m in methods if m in t), key=lambda m: statistics.fmean(t[m].values()))
    return " < ".join(ranked)


def system_part(results: Path, system: str
                ) -> tuple[list[str], list[str], dict[tuple[str, str, str], tuple[float, float]]]:
    """comparison.md lines, README lines and the tests of one system."""
    groups = by_method(results / system / "runs", system)
    if "random" not in groups or not any(m in groups for m in NEW):
        return [], [], {}
    base = {f: baseline(group_finals(groups["random"], f)) for f in FAMILIES}
    order = [m for m in ("random", *PAPER, *NEW) if m in groups]
    rows, t = table(groups, base, order)
    new = [m for m in NEW if m in groups]
    test_rows, res = tests(t, new, [m for m in ("random", *PAPER) if m in groups])
    md = [f"## {SYSTEMS.get(system, system)} ({system})", "", *rows, "",
          "Each new method against each of the others:", "", *test_rows, ""]
    readme = [f"**{SYSTEMS.get(system, system)}**, one-step error ÷ random best first: "
              f"{_best(t['one-step'], order)}; long-term: {_best(t['long-term'], order)}.",
              "", *rows, ""]
    for name, setting in ABLATIONS.items():
        ab = by_method(results / system / f"runs_{name}", system)
        if not ab:
            continue
        ab_rows, ab_t = table(ab, base, [m for m in ("random", *PAPER, *NEW) if m in ab])
        gains = []
        for m in (x for x in ("random", *PAPER, *NEW) if x in ab and x in groups):
            for measure in ("one-step", "long-term"):
                test = paired(ab_t[measure][m], t[measure][m])
                gains.append(f"| {m} | {measure} | {test.seeds} | {test.better_by:+.3g} | "
                             f"{test.p:.2g} |")
        md += [f"### {system} with `{setting}`", "", "Errors ÷ random on the default model's scale "
               "(random actions with the paper's model = 1):", "", *ab_rows, "",
               f"What `{setting}` gains over the default model, per method (paired):", "",
               "| method | measure | seeds | better by (median) | p (one-sided) |",
               "|---|---|---|---|---|", *gains, ""]
        readme += [f"With `{setting}` (same scale; one-step best first: "
                   f"{_best(ab_t['one-step'], list(ab))}):", "", *ab_rows, ""]
    figure = results / system / "trajectories.png"
    if figure.is_file():
        readme += [f"![where each method went, {system}](results/{system}/trajectories.png)", ""]
    return md, readme, res


def beyond_sections(results: Path, systems: list[str]) -> tuple[list[str], list[str]]:
    """comparison.md's "Beyond the paper" part and the README's section body."""
    md, readme, all_tests = ["# Beyond the paper", "", EXPLAINED, ""], [], {}
    for system in systems:
        m, r, res = system_part(results, system)
        md, readme = md + m, readme + r
        if res:
            all_tests[system] = res
    if not all_tests:
        return [], ["The study of the new methods has not run yet (`METHODS=\"reach mi\" "
                    "bash benchmarks/study.sh`)."]
    verdict = ["Does one method beat each of Sepa, Info, Glob and iGlob on the one-step and "
               f"the long-term error on every system (one-sided paired Wilcoxon, p < {ALPHA})?",
               "",
               *aim([m for m in NEW if any((m, "sepa", "one-step") in r
                                           for r in all_tests.values())], all_tests), ""]
    return md + ["## The aim", "", *verdict], [*readme, *verdict]
