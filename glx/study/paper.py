"""The study against the paper: ``results/comparison.md`` and the results in the docs.

``python -m glx.study docs`` reads the study's runs (``results/<system>/runs``, made by
``python -m glx.study run``) and writes ``results/comparison.md``: for each system the
paper's claims of §V beside what was measured, each ordering claim with a paired
one-sided Wilcoxon signed-rank test over seeds (runs of one seed share their initial
data), and the paper's Table 2 beside glx's times; then the blocks ``results`` and
``beyond`` of ``docs/results.md`` and ``headline`` of ``README.md`` from the same numbers.
Nothing in them is typed by hand. Errors ÷ random and tests as in ``glx.study.stats``.
"""

from __future__ import annotations

import statistics
from collections import defaultdict
from pathlib import Path
from typing import NamedTuple

from scipy.stats import spearmanr

from glx.methods.catalog import method_names
from glx.report import Group, in_loop_seconds, load_sweep
from glx.study.beyond import beyond_sections
from glx.study.blocks import write_block
from glx.study.runs import PAPER, SYSTEMS, exploration, group_error_ratios, runs_dir
from glx.study.stats import ALPHA, ERROR_COLUMNS, cell, paired, verdict

#: the paper's Table 2: seconds per run of each method on each system (Info on the
#: reachers: its first 4 iterations, the paper stopped there for memory)
TABLE_2 = {
    "cartpole": {"sepa": 101, "info": 786, "glob": 179, "iglob": 140},
    "reacher2": {"sepa": 1221, "glob": 1933, "iglob": 1799, "info": 1499},
    "reacher3": {"sepa": 5488, "glob": 7288, "iglob": 7342, "info": 3870},
}

# §V: (better, worse) pairs of the paper's orderings; "≈" pairs are reported, not tested
CLAIMS = {
    "cartpole": {"order": [("glob", "sepa"), ("iglob", "sepa"), ("sepa", "info"),
                           ("iglob", "glob")],
                 "text": "Glob and iGlob best, then Sepa, Info worst; iGlob slightly "
                         "better than Glob"},
    "reacher2": {"order": [("glob", "info"), ("iglob", "info"), ("info", "sepa"),
                           ("iglob", "glob")],
                 "text": "Glob ≈ iGlob best, then Info, Sepa worst; iGlob better than Glob"},
    "reacher3": {"order": [("glob", "info"), ("iglob", "info"), ("info", "sepa"),
                           ("iglob", "glob")],
                 "text": "Glob ≈ iGlob best, then Info, Sepa worst"},
}
#: the paper's comparison: its four methods and the random baseline, in glx's order
PAPER_ORDER = [m for m in method_names() if m in ("random", *PAPER)]


def restart_gap(groups: list[Group],
                method: str = "info") -> tuple[float, float, int] | None:
    """How much worse than the best restart the median and worst restarts of
    ``method``'s planning problem (Info: eq. 11) end, relative, median over all
    iterations and seeds: what one start would lose (the paper used one)."""
    by = {g.method: g for g in groups}
    if method not in by:
        return None
    med, worst = [], []
    for run in by[method].runs:
        for record in run.records:
            fvals = (record.plan or {}).get("trajectory/fvals")
            if fvals and min(fvals) != 0:
                best = min(fvals)
                med.append((statistics.median(fvals) - best) / abs(best))
                worst.append((max(fvals) - best) / abs(best))
    if not med:
        return None
    restarts = int(by[method].runs[0].config["planner.restarts"])
    return statistics.median(med), statistics.median(worst), restarts


def target_stats(groups: list[Group]) -> dict[str, tuple[float, float, str]]:
    """Per target-seeking method: the share of its targets (x* or x̄0) on the box's
    boundary, the median closest distance its executed rollout came to the target
    (in the normalised units of the reach cost), and the dimensions most often at
    the boundary."""
    out = {}
    for g in groups:
        on, dist, dims = [], [], defaultdict(int)
        for run in g.runs:
            for record in run.records:
                plan = record.plan or {}
                if "target_on_boundary" in plan:
                    on.append(bool(plan["target_on_boundary"]))
                    dist.append(float(plan["target_closest_distance"]))
                    for d in plan.get("target_boundary_dims", []):
                        dims[d] += 1
        if on:
            top = sorted(dims, key=dims.get, reverse=True)[:3]
            out[g.method] = (statistics.fmean(on), statistics.median(dist),
                                     ", ".join(top))
    return out


class Tables(NamedTuple):
    """One system's per-seed tables: ``{method: {seed: value}}`` of one-step and long-term
    error ÷ random and of the final exploration ratio."""

    one: dict[str, dict[int, float]]
    long: dict[str, dict[int, float]]
    explore: dict[str, dict[int, float]]

    @classmethod
    def of(cls, groups: list[Group]) -> Tables:
        by = {g.method: g for g in groups}
        return cls(group_error_ratios(by, "onestep_rmse"),
                   group_error_ratios(by, "longterm_rmse"), exploration(by))

    def rows(self, methods: list[str]) -> list[str]:
        return [f"| method | {ERROR_COLUMNS} | exploration ratio |", "|---|---|---|---|",
                *(f"| {m} | {cell(self.one[m])} | {cell(self.long[m])} | "
                  f"{cell(self.explore[m])} |" for m in methods)]


def claims(system: str, t: Tables, methods: list[str]
           ) -> tuple[list[str], list[tuple[str, str, list[str]]]]:
    """Every method against random, then the paper's orderings (§V), on each measure: the
    comparison.md rows and each claim's verdicts (one-step, long-term, exploration)."""
    rows, verdicts = [], []
    pairs = [(m, "random") for m in methods if m != "random"] + CLAIMS[system]["order"]
    for better, worse in pairs:
        held = []
        for name, table, low in (("one-step", t.one, True), ("long-term", t.long, True),
                                 ("exploration", t.explore, False)):
            if better not in table or worse not in table:
                continue
            test = paired(table[better], table[worse], low)
            held.append(verdict(test))
            rows.append(f"| {better} better than {worse} | {name} | {test.seeds} | "
                        f"{test.wins} | {test.better_by:+.3g} | {test.p:.3g} | "
                        f"{test.p_opposite:.3g} | {held[-1]} |")
        verdicts.append((better, worse, held))
    return rows, verdicts


def findings(groups: list[Group], t: Tables, methods: list[str]) -> list[str]:
    """comparison.md's notes under a system's tests: exploration against accuracy, where
    the steered targets lay, and what Info's restarts are worth."""
    means = {m: statistics.fmean(t.one[m].values()) for m in methods}
    rho = spearmanr([means[m] for m in methods],
                    [statistics.fmean(t.explore[m].values()) for m in methods]).statistic
    lines = ["", f"Exploration ratio vs one-step error ÷ random over the {len(methods)} "
             f"methods: Spearman ρ = {rho:.2f} (the paper's claim predicts a negative ρ: more "
             "exploration, lower error).", ""]
    targets = target_stats(groups)
    if targets:
        lines += ["Targets of the methods that steer to one (x* of eq. 10, x̄0 of eq. 17): "
                  + "; ".join(f"{m}: {100 * on:.0f} % on the box's boundary (most often "
                              f"{dims}), closest approach {dist:.2f} (median; box half-widths = 1)"
                              for m, (on, dist, dims) in targets.items())
                  + "." + (" The maxima of eqs. 10 and 17 lie on the box's boundary since the "
                           "GP's variance grows with the distance from the data: the "
                           "target-seeking methods all steer toward far corners of the box, "
                           "out of reach within M steps, which makes them alike."
                           if min(on for on, _, _ in targets.values()) > 0.5 else ""), ""]
    gap = restart_gap(groups)
    if gap is not None:
        lines += [f"Info's eq. 11, solved by glx from {gap[2]} restarts "
                  "at once (L-BFGS-B, exact gradients through the mean-and-variance "
                  f"rollout): the median restart ends {100 * gap[0]:.1f} % and the worst "
                  f"{100 * gap[1]:.1f} % above the best one's objective (median over "
                  "iterations and seeds). The paper solved it by multiple shooting with CasADi, "
                  "a local solver (no restarts are mentioned), and names a bad local optimum "
                  "as Info's weakness; a single start here would typically end where the "
                  "median restart does.", ""]
    return lines


def system_section(system: str, groups: list[Group], n_iter: int
                   ) -> tuple[list[str], list[str]]:
    """(comparison.md lines, docs/results.md lines) of one system."""
    t = Tables.of(groups)
    methods = [m for m in PAPER_ORDER if m in t.one]
    k = min(len(v) for v in t.one.values())
    rows, verdicts = claims(system, t, methods)
    lines = [f"## {SYSTEMS.get(system, system)} ({system}, {n_iter} iterations, {k} seeds)", "",
             f"Paper (§V): {CLAIMS[system]['text']}; exploration ratios track accuracy.", "",
             *t.rows(methods), "",
             "Error ÷ random: the mean over dimensions of the final RMSE divided by random "
             "actions' mean final RMSE (lower is better); mean ± std over seeds.", "",
             "Columns: *seeds* both methods have; *better wins*: seeds where the claimed "
             "better method is better; *better by*: the median over seeds of how much it is "
             "better, positive where the claim holds (for errors ÷ random: the other's minus "
             "its own; for the exploration ratio: its own minus the other's); one-sided "
             "Wilcoxon p of the claim and of its opposite.", "",
             "| claim | measure | seeds | better wins | better by (median) | p (Wilcoxon, "
             "one-sided) | p of the opposite | holds |", "|---|---|---|---|---|---|---|---|",
             *rows, *findings(groups, t, methods)]
    order = " < ".join(sorted(methods, key=lambda m: statistics.fmean(t.one[m].values())))
    doc = [f"**{SYSTEMS.get(system, system)}** ({k} seeds, {n_iter} iterations; "
           f"paper: {CLAIMS[system]['text']}). One-step error ÷ random, best first: "
           f"{order}.", "", *t.rows(methods),
           "", f"Paired tests over seeds (one-step / long-term / exploration ratio; yes: "
           f"p < {ALPHA}; reversed: the opposite holds at p < {ALPHA}):"]
    doc += [f"* {better} better than {worse}: " + " / ".join(held)
            for better, worse, held in verdicts if held]
    return lines, [*doc, ""]


def time_section(sweeps: dict[str, list[Group]]) -> list[str]:
    """In-loop seconds per run in the study beside the paper's Table 2."""
    lines = ["## Time per run beside the paper's Table 2", "",
             "In-loop seconds per run (mean ± std over seeds; the sum of the fit, plan, "
             "execute and evaluate phases) in the study, two jobs at a time on this 2-core "
             "machine (`benchmarks/results/runtime.md` times one run at a time); the "
             "paper's figure and the ratio "
             "beside it. Info on the reachers: the paper's figure covers 4 iterations, glx's "
             "all of them (its first 4 in parentheses).", "",
             "| system | " + " | ".join(PAPER) + " |",
             "|---|---|---|---|---|"]
    for system, groups in sweeps.items():
        cells = []
        by = {g.method: g for g in groups}
        for m in PAPER:
            if m not in by:
                cells.append("-")
                continue
            t = [in_loop_seconds(r) for r in by[m].runs]
            cell = f"{statistics.fmean(t):.1f} ± {statistics.stdev(t):.1f} s"
            paper = TABLE_2[system][m]
            if m == "info" and system != "cartpole":
                t4 = [in_loop_seconds(r, up_to=4) for r in by[m].runs]
                cell += f" ({statistics.fmean(t4):.1f} s)"
                ratio = paper / statistics.fmean(t4)
            else:
                ratio = paper / statistics.fmean(t)
            cells.append(f"{cell}; paper {paper} s ({ratio:.0f}×)")
        lines.append(f"| {system} | " + " | ".join(cells) + " |")
    return lines




def paper_sweeps(results: Path) -> tuple[dict[str, list[Group]], list[str], list[str]]:
    """The study's groups of the paper's methods per system, and the comparison.md and
    docs lines of each complete system (a system in progress gets a line saying so)."""
    sweeps, lines, doc = {}, [], []
    for system in SYSTEMS:
        runs = runs_dir(results, system)
        if not runs.is_dir():
            continue
        sweep = load_sweep(runs)
        if system not in sweep.groups:
            continue
        groups = [g for g in sweep.groups[system] if g.method in PAPER_ORDER]
        methods = [g.method for g in groups]
        if len(set(methods)) != len(groups):
            raise SystemExit(f"{runs}: expected one group per method; got "
                             f"{[g.label for g in groups]}")
        if set(methods) != set(PAPER_ORDER):
            done = len(sweep.jobs("complete"))
            lines += [f"## {SYSTEMS[system]} ({system}): in progress, {done} runs complete "
                      f"(methods {', '.join(methods)})", ""]
            doc += [f"**{SYSTEMS[system]}**: the study is in progress ({done} runs "
                    "complete); `python -m glx.study run` continues it.", ""]
            continue
        sweeps[system] = groups
        sec, rd = system_section(system, groups, groups[0].iterations[-1])
        lines, doc = lines + sec, doc + rd
        if sweep.jobs("incomplete") or sweep.jobs("failed"):
            note = (f"{len(sweep.jobs('incomplete'))} incomplete and "
                    f"{len(sweep.jobs('failed'))} failed jobs left out (see "
                    f"results/{system}/report.md)")
            lines, doc = lines + [f"Note: {note}.", ""], doc + [f"Note: {note}.", ""]
    return sweeps, lines, doc


def write_docs(results: Path, docs: Path, readme: Path | None = None) -> list[str]:
    """Write ``results/comparison.md``, the ``results`` and ``beyond`` blocks of ``docs``
    (``docs/results.md``) and, given ``readme``, its ``headline`` block; return
    comparison.md's lines."""
    sweeps, lines, doc = paper_sweeps(results)
    if not sweeps:
        raise SystemExit(f"no study runs under {results}/<system>/runs")
    lines = ["# glx against the paper", "",
             "Generated by `python -m glx.study docs` from the study's runs "
             "(`python -m glx.study run`). Paired tests: one-sided Wilcoxon signed-rank over "
             f"seeds, 'yes' where p < {ALPHA}, 'reversed' where the opposite ordering holds at "
             f"p < {ALPHA}.", "", *lines, *time_section(sweeps), ""]
    beyond_md, beyond_doc, headline = beyond_sections(results, list(sweeps))
    (results / "comparison.md").write_text("\n".join(lines + beyond_md))
    generated = ["", "Generated by `python -m glx.study docs` from `results/`; the paired "
                 "tests in full in `results/comparison.md`.", ""]
    write_block(docs, "beyond", [*generated, *beyond_doc])
    write_block(docs, "results", [
        *generated[:-1], "Per-system reports with figures in `results/<system>/report.md`.",
        "", *doc, "In-loop seconds per run in the study (two jobs at a time) beside the "
        "paper's Table 2 (Info on the reachers: its first 4 iterations in parentheses, as "
        "the paper's figure):", "", *time_section(sweeps)[-len(sweeps) - 2:], ""])
    if readme is not None:
        write_block(readme, "headline", ["", *headline, ""])
    return lines + beyond_md
