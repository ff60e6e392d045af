"""The study beyond the paper: glx's new methods, the field's baselines and closed-loop
execution against the paper's methods, and the ablations.

For ``glx.study.paper.write_docs``: comparison.md's "Beyond the paper" part, the
``beyond`` block of ``docs/results.md`` and the README's headline. Errors ÷ random and
paired tests as in ``glx.study.stats``.
"""

from __future__ import annotations

import statistics
from itertools import pairwise
from pathlib import Path
from typing import NamedTuple

from glx.methods.catalog import field_methods
from glx.outputs import REACHED_WITHIN
from glx.report import Group
from glx.study.runs import (
    ABLATIONS,
    NEW,
    PAPER,
    SETTINGS,
    SYSTEMS,
    exploration,
    group_error_ratios,
    group_finals,
    groups_by_method,
    runs_dir,
)
from glx.study.stats import (
    ALPHA,
    ERROR_COLUMNS,
    FAMILIES,
    cell,
    paired,
    pool_calibration,
    random_baseline,
)

#: the field's baselines (greedy, RHC, OPAX, IMSPE), beside glx's new methods
FIELD = tuple(field_methods())
#: the setting of closed-loop execution (``glx.study.runs.SETTINGS``) and its suffix
CLOSED = "closed"

#: comparison.md's words on this part
EXPLAINED = ("Errors ÷ random as in the study's comparison above, on the default model's scale: "
             "the mean over GP-state dimensions of the final RMSE divided by random "
             "actions' mean final RMSE with the default model (1 = random actions with the "
             "paper's model). Paired tests: one-sided Wilcoxon signed-rank over the seeds "
             "both have; \"better by\" is the median over seeds of how much the first "
             "method is better, positive for every measure.")


#: the tables' order: random, the paper's methods, glx's new ones, the field's
ORDER = ("random", *PAPER, *NEW, *FIELD)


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
    for name in ABLATIONS:
        setting = SETTINGS[name]
        ab = groups_by_method(runs_dir(results, system, name), system)
        if not ab:
            continue
        ab_rows, ab_t = table(ab, base, [m for m in ORDER if m in ab])
        gains = []
        for m in (x for x in ORDER if x in ab and x in groups):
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
        new = [m for m in NEW if m in ab]
        if new:
            doc += [f"Within `{setting}`, against the paper's four (one-sided paired, "
                    f"p < {ALPHA}): " + "; ".join(standing(ab_t, m, list(PAPER)) for m in new)
                    + ".", ""]
    return md, doc


def standing(t: dict[str, dict[str, dict[int, float]]], method: str,
             others: list[str]) -> str:
    """One sentence: ``method`` against each of ``others`` on the one-step and the
    long-term error, ahead or behind where a one-sided paired test says so at ``ALPHA``,
    level otherwise."""
    parts = []
    for measure in ("one-step", "long-term"):
        ahead, behind, level = [], [], []
        for o in others:
            if method not in t[measure] or o not in t[measure]:
                continue
            test = paired(t[measure][method], t[measure][o])
            if test.p < ALPHA:
                ahead.append(f"{o} (p = {test.p:.2g})")
            elif test.p_opposite < ALPHA:
                behind.append(f"{o} (p = {test.p_opposite:.2g})")
            else:
                level.append(o)
        said = [f"ahead of {', '.join(ahead)}" if ahead else "",
                f"behind {', '.join(behind)}" if behind else "",
                f"level with {', '.join(level)}" if level else ""]
        parts.append(f"{measure} " + "; ".join(x for x in said if x))
    return f"`{method}` " + " — ".join(parts)


def _plans(group: Group) -> list[dict]:
    return [r.plan for run in group.runs for r in run.records if r.plan]


def reach_stats(group: Group) -> tuple[float, float] | None:
    """The share of an iteration's steered targets the executed rollout came within
    ``glx.outputs.REACHED_WITHIN`` of (the records' ``target_reached``), and the median
    distance between the model's mean prediction of the executed actions and the true
    state where the informative segment starts (both in box half-widths); ``None`` for
    a method without targets."""
    plans = [p for p in _plans(group) if "target_reached" in p]
    if not plans:
        return None
    errors = [p["segment_start_error"] for p in plans if "segment_start_error" in p]
    return (statistics.fmean(p["target_reached"] for p in plans),
            statistics.median(errors) if errors else float("nan"))


def closed_loop(groups: dict[str, Group], closed: dict[str, Group],
                t: dict[str, dict[str, dict[int, float]]],
                ct: dict[str, dict[str, dict[int, float]]]) -> list[str]:
    """Open against closed loop per method: both errors (paired), the targets reached,
    the segment-start error, the re-plans and what they cost."""
    rows = ["| method | measure | seeds | closed better by (median) | p (one-sided) | p of "
            "the opposite |", "|---|---|---|---|---|---|"]
    both = [m for m in ORDER if m in closed and m in groups]
    for m in both:
        for measure in ("one-step", "long-term"):
            test = paired(ct[measure][m], t[measure][m])
            rows.append(f"| {m} | {measure} | {test.seeds} | {test.better_by:+.3g} | "
                        f"{test.p:.2g} | {test.p_opposite:.2g} |")
    steer = [f"| method | targets reached within {REACHED_WITHIN} (open / closed) | segment-start "
             "error, median (open / closed) | re-plans per iteration | plan s per run "
             "(open / closed) |", "|---|---|---|---|---|"]
    for m in both:
        o, c = reach_stats(groups[m]), reach_stats(closed[m])
        replans = [p.get("replan/count", 0) for p in _plans(closed[m])]
        secs = [statistics.median(sum(r.time.get("plan", 0.0) for r in run.records)
                                  for run in g.runs) for g in (groups[m], closed[m])]
        steer.append(f"| {m} | " + (f"{100 * o[0]:.0f} % / {100 * c[0]:.0f} % | {o[1]:.2f} "
                                    f"/ {c[1]:.2f}" if o and c else "– | –")
                     + f" | {statistics.fmean(replans) if replans else 0:.1f} | "
                       f"{secs[0]:.1f} / {secs[1]:.1f} |")
    return ["Closed loop against open loop, per method (paired over seeds):", "", *rows, "",
            *steer, ""]


def calibration(groups: dict[str, Group], methods: list[str]) -> list[str]:
    """Where each method's final model is over-confident: the RMS of its one-step
    standardised errors by distance from its training inputs (the records'
    ``calibration``, pooled over seeds by ``glx.study.stats.pool_calibration``;
    the share of the evaluation's points in each bin beside it) and its final one-step
    NLPD (mean over dimensions and seeds). ``[]`` where no run has the record (runs
    older than it)."""
    finals = {m: [run.records[-1] for run in groups[m].runs
                  if run.records[-1].calibration is not None] for m in methods}
    finals = {m: recs for m, recs in finals.items() if recs}
    if not finals:
        return []
    edges = next(iter(finals.values()))[0].calibration["edges"]
    bins = [f"{lo:g}–{hi:g}" for lo, hi in pairwise(edges)] + [f"≥ {edges[-1]:g}"]
    rows = [f"| method | seeds | {' | '.join(bins)} | one-step NLPD |",
            "|---|---|" + "---|" * (len(bins) + 1)]
    for m, recs in finals.items():
        pooled = pool_calibration([r.calibration for r in recs])
        total = sum(pooled["n"])
        cells = [f"{z:.2f} ({k / total:.0%})" if k / total >= 0.01 else
                 f"{z:.2f} (<1%)" if z is not None else "–"
                 for z, k in zip(pooled["rms_z"], pooled["n"], strict=True)]
        nlpd = statistics.fmean(statistics.fmean(r.onestep_nlpd.values()) for r in recs)
        rows.append(f"| {m} | {len(recs)} | {' | '.join(cells)} | {nlpd:.3g} |")
    return ["Calibration of the final models: the RMS of the one-step standardised errors "
            "(true − mean) / sd by distance from the training inputs (inputs scaled to "
            "half-widths of the box and the action bounds; in brackets the share of the "
            "evaluation's points at that distance), pooled over seeds. 1 is calibrated, "
            "above 1 over-confident:", "", *rows, ""]


class SystemPart(NamedTuple):
    """One system's part: comparison.md and docs lines, the paired tests of glx's methods
    (``{(method, other, measure): (better by, p)}``) and the per-seed tables."""

    md: list[str]
    doc: list[str]
    tests: dict[tuple[str, str, str], tuple[float, float]]
    tables: dict[str, dict[str, dict[int, float]]]


def system_part(results: Path, system: str) -> SystemPart:
    """The new methods, the field's and the closed-loop variants against the paper's
    methods on one system, and its ablations."""
    groups = groups_by_method(runs_dir(results, system), system)
    if "random" not in groups or not any(m in groups for m in (*NEW, *FIELD)):
        return SystemPart([], [], {}, {})
    base = {f: random_baseline(group_finals(groups["random"], f)) for f in FAMILIES}
    order = [m for m in ORDER if m in groups]
    rows, t = table(groups, base, order)
    closed = groups_by_method(runs_dir(results, system, CLOSED), system)
    closed_md = []
    if closed:
        c_rows, ct = table(closed, base, [m for m in ORDER if m in closed])
        closed_md = [f"### {system}, closed loop (`{SETTINGS[CLOSED]}`)", "",
                     "Errors ÷ random on the same scale:", "", *c_rows, "",
                     *closed_loop(groups, closed, t, ct)]
        for measure, per in ct.items():  # the variants join the tables as <method>+closed
            t[measure].update({f"{m}+{CLOSED}": v for m, v in per.items()})
    mine = [m for m in t["one-step"] if m in (*NEW, *FIELD) or m.endswith(f"+{CLOSED}")]
    test_rows, res = tests(t, mine, [m for m in ("random", *PAPER) if m in groups])
    md = [f"## {SYSTEMS.get(system, system)} ({system})", "", *rows, "",
          "Each new method, field baseline and closed-loop variant against random and the "
          "paper's methods:", "", *test_rows, "", *closed_md, *calibration(groups, order)]
    doc = [f"**{SYSTEMS.get(system, system)}**, one-step error ÷ random best first: "
           f"{_best(t['one-step'], list(t['one-step']))}; long-term: "
           f"{_best(t['long-term'], list(t['long-term']))}.", "", *rows, ""]
    if closed:
        doc += closed_md
    doc += calibration(groups, order)
    ab_md, ab_doc = ablations(results, system, groups, base, t)
    md, doc = md + ab_md, doc + ab_doc
    for name, label in (("trajectories.png", "where each method went"),
                        (f"{CLOSED}/trajectories.png", "where each method went, closed loop")):
        if (results / system / name).is_file():
            doc += [f"![{label}, {system}](../results/{system}/{name})", ""]
    return SystemPart(md, doc, res, t)


def headline(tables: dict[str, dict[str, dict[str, dict[int, float]]]]) -> list[str]:
    """The README's table: every method's mean one-step / long-term error ÷ random on each
    system (the best of each column in bold), for the methods with all of the study's
    seeds on every system (as many as the most any method has there): a method still
    running on one of them waits, so that no row is a mean over fewer seeds."""
    systems = list(tables)
    seeds = {s: max(len(v) for v in tables[s]["one-step"].values()) for s in systems}
    methods = [m for m in tables[systems[0]]["one-step"]
               if all(len(tables[s][ms].get(m, {})) == seeds[s] for s in systems
                      for ms in ("one-step", "long-term"))]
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
    candidates = list(dict.fromkeys(m for r in all_tests.values() for (m, o, _) in r
                                    if o == "sepa"))
    verdict = ["Does one method beat each of Sepa, Info, Glob and iGlob on the one-step and "
               f"the long-term error on every system (one-sided paired Wilcoxon, p < {ALPHA})?",
               "", *aim(candidates, all_tests), ""]
    return md + ["## The aim", "", *verdict], [*doc, *verdict], headline(tables)
