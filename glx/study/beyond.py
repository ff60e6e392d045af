"""The study beyond the paper: the new methods against the paper's, and the ablations.

For ``glx.study.paper.write_docs``: comparison.md's "Beyond the paper" part, the
``beyond`` block of ``docs/results.md`` and the README's headline. Errors ÷ random and
paired tests as in ``glx.study.stats``.
"""

from __future__ import annotations

import statistics
from pathlib import Path
from typing import NamedTuple

from glx.report import Group
from glx.study.runs import (
    ABLATIONS,
    NEW,
    PAPER,
    SYSTEMS,
    exploration,
    group_error_ratios,
    group_finals,
    groups_by_method,
    runs_dir,
)
from glx.study.stats import ALPHA, ERROR_COLUMNS, FAMILIES, cell, paired, random_baseline

#: comparison.md's words on this part
EXPLAINED = ("Errors ÷ random as in the study's comparison above, on the default model's scale: "
             "the mean over GP-state dimensions of the final RMSE divided by random "
             "actions' mean final RMSE with the default model (1 = random actions with the "
             "paper's model). Paired tests: one-sided Wilcoxon signed-rank over the seeds "
             "both have; \"better by\" is the median over seeds of how much the first "
             "method is better, positive for every measure.")


def table(groups: dict[str, Group], base: dict[str, dict[str, float]], methods: list[str]
          ) -> tuple[list[str], dict[str, dict[str, dict[int, float]]]]:
    """Markdown rows of errors ÷ random and exploration; and the per-seed tables behind
    them."""
    t = {"one-step": group_error_ratios(groups, "onestep_rmse", base["onestep_rmse"]),
         "long-term": group_error_ratios(groups, "longterm_rmse", base["longterm_rmse"]),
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


def ablations(results: Path, system: str, groups: dict[str, Group],
              base: dict[str, dict[str, float]], t: dict[str, dict[str, dict[int, float]]]
              ) -> tuple[list[str], list[str]]:
    """comparison.md and docs lines of a system's ablations (``ABLATIONS``)."""
    md, doc = [], []
    for name, setting in ABLATIONS.items():
        ab = groups_by_method(runs_dir(results, system, name), system)
        if not ab:
            continue
        ab_rows, ab_t = table(ab, base, [m for m in ("random", *PAPER, *NEW) if m in ab])
        gains = []
        for m in (x for x in ("random", *PAPER, *NEW) if x in ab and x in groups):
            for measure in ("one-step", "long-term"):
                test = paired(ab_t[measure][m], t[measure][m])
                gains.append(f"| {m} | {measure} | {test.seeds} | {test.better_by:+.3g} | "
                             f"{test.p:.2g} |")
        md += [f"### {system} with `{setting}`", "", "Errors ÷ random on the default model's "
               "scale (random actions with the paper's model = 1):", "", *ab_rows, "",
               f"What `{setting}` gains over the default model, per method (paired):", "",
               "| method | measure | seeds | better by (median) | p (one-sided) |",
               "|---|---|---|---|---|", *gains, ""]
        doc += [f"With `{setting}` (same scale; one-step best first: "
                f"{_best(ab_t['one-step'], list(ab))}):", "", *ab_rows, ""]
    return md, doc


class SystemPart(NamedTuple):
    """One system's part: comparison.md and docs lines, the paired tests of the new
    methods (``{(method, other, measure): (better by, p)}``) and the per-seed tables."""

    md: list[str]
    doc: list[str]
    tests: dict[tuple[str, str, str], tuple[float, float]]
    tables: dict[str, dict[str, dict[int, float]]]


def system_part(results: Path, system: str) -> SystemPart:
    """The new methods against the paper's on one system, and its ablations."""
    groups = groups_by_method(runs_dir(results, system), system)
    if "random" not in groups or not any(m in groups for m in NEW):
        return SystemPart([], [], {}, {})
    base = {f: random_baseline(group_finals(groups["random"], f)) for f in FAMILIES}
    order = [m for m in ("random", *PAPER, *NEW) if m in groups]
    rows, t = table(groups, base, order)
    new = [m for m in NEW if m in groups]
    test_rows, res = tests(t, new, [m for m in ("random", *PAPER) if m in groups])
    md = [f"## {SYSTEMS.get(system, system)} ({system})", "", *rows, "",
          "Each new method against each of the others:", "", *test_rows, ""]
    doc = [f"**{SYSTEMS.get(system, system)}**, one-step error ÷ random best first: "
           f"{_best(t['one-step'], order)}; long-term: {_best(t['long-term'], order)}.",
           "", *rows, ""]
    ab_md, ab_doc = ablations(results, system, groups, base, t)
    md, doc = md + ab_md, doc + ab_doc
    if (results / system / "trajectories.png").is_file():
        doc += [f"![where each method went, {system}](../results/{system}/trajectories.png)",
                ""]
    return SystemPart(md, doc, res, t)


def headline(tables: dict[str, dict[str, dict[str, dict[int, float]]]]) -> list[str]:
    """The README's table: every method's mean one-step / long-term error ÷ random on each
    system (the best of each column in bold)."""
    systems = list(tables)
    methods = [m for m in ("random", *PAPER, *NEW) if all(m in tables[s]["one-step"]
                                                           for s in systems)]
    mean = {(s, ms, m): statistics.fmean(tables[s][ms][m].values())
            for s in systems for ms in ("one-step", "long-term") for m in methods}
    best = {(s, ms): min(methods, key=lambda m: mean[(s, ms, m)])
            for s in systems for ms in ("one-step", "long-term")}

    def shown(s: str, ms: str, m: str) -> str:
        text = f"{mean[(s, ms, m)]:.3g}"
        return f"**{text}**" if best[(s, ms)] == m else text

    return [f"| method | {' | '.join(SYSTEMS.get(s, s) for s in systems)} |",
            "|---|" + "---|" * len(systems),
            *(f"| {m} | " + " | ".join(f"{shown(s, 'one-step', m)} / {shown(s, 'long-term', m)}"
                                       for s in systems) + " |" for m in methods)]


def beyond_sections(results: Path, systems: list[str]
                    ) -> tuple[list[str], list[str], list[str]]:
    """comparison.md's "Beyond the paper" part, the docs' block and the README's headline."""
    md, doc, all_tests, tables = ["# Beyond the paper", "", EXPLAINED, ""], [], {}, {}
    for system in systems:
        part = system_part(results, system)
        md, doc = md + part.md, doc + part.doc
        if part.tests:
            all_tests[system], tables[system] = part.tests, part.tables
    if not all_tests:
        return [], ["The study of the new methods has not run yet (`python -m glx.study run "
                    "--methods reach mi`)."], []
    verdict = ["Does one method beat each of Sepa, Info, Glob and iGlob on the one-step and "
               f"the long-term error on every system (one-sided paired Wilcoxon, p < {ALPHA})?",
               "",
               *aim([m for m in NEW if any((m, "sepa", "one-step") in r
                                           for r in all_tests.values())], all_tests), ""]
    return md + ["## The aim", "", *verdict], [*doc, *verdict], headline(tables)
