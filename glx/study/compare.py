"""Did a change cost accuracy? Two sets of runs of the same seeds, paired.

* ``before_after``: two sets of study runs (a study's ``results/<system>/runs`` and a
  copy made before a change), per method and GP-state dimension: the final one-step and
  long-term RMSE, mean ± std over the seeds both have, the paired after − before
  difference and its two-sided Wilcoxon signed-rank p; a dimension is "worse" where
  after is higher at p < 0.05, and "worse after Holm" where that holds with Holm's
  correction over every test of the comparison (many tests at 0.05 find about one in
  twenty by chance).
* ``model_pair``: two sets of runs of one method with different models, per seed the
  final one-step and long-term score (``Record.onestep_score``) and the in-loop time.
"""

from __future__ import annotations

import statistics
from pathlib import Path

from glx.report.tables import mean_std_cell
from glx.study.runs import complete_runs
from glx.study.stats import ALPHA, FAMILIES, holm, two_sided

#: a run's measures compared by ``model_pair``
MEASURES = {"final one-step score": lambda r: r[-1].onestep_score,
            "final long-term score": lambda r: r[-1].longterm_score,
            "in-loop s": lambda r: sum(x.in_loop_seconds for x in r)}


def finals(runs: Path, method: str) -> dict[int, dict[str, dict[str, float]]]:
    """``{seed: {family: the final record's values}}`` of the complete runs."""
    return {s: {f: getattr(r[-1], f) for f in FAMILIES}
            for s, r in complete_runs(runs, method).items()}


def _dimension_rows(a: dict, b: dict, seeds: list[int], family: str,
                    tests: list[tuple[float, bool]]) -> list[str]:
    """One family's table of before/after per dimension; its tests appended to ``tests``."""
    dims = list(a[seeds[0]][family])
    cells: dict[str, list[str]] = {"before": [], "after": [], "after − before": [],
                                   "p (two-sided)": [], "worse": []}
    for d in dims:
        x, y = [a[s][family][d] for s in seeds], [b[s][family][d] for s in seeds]
        diff = [q - p for p, q in zip(x, y, strict=True)]
        p = two_sided(x, y)
        up = statistics.median(diff) > 0
        tests.append((p, up))
        cells["before"].append(mean_std_cell(x))
        cells["after"].append(mean_std_cell(y))
        cells["after − before"].append(mean_std_cell(diff))
        cells["p (two-sided)"].append(f"{p:.2g}")
        cells["worse"].append("**yes**" if p < ALPHA and up else "no")
    return ["| | " + " | ".join(dims) + " |", "|---|" + "---|" * len(dims),
            *(f"| {k} | " + " | ".join(v) + " |" for k, v in cells.items()), ""]


def before_after(before: Path, after: Path, methods: list[str]
                 ) -> tuple[list[str], int, int]:
    """The tables, the dimensions worse after at p < 0.05, and those worse after Holm."""
    tests: list[tuple[float, bool]] = []
    lines = []
    for m in methods:
        a, b = finals(before, m), finals(after, m)
        seeds = sorted(set(a) & set(b))
        if len(seeds) < 2:
            continue
        for family in FAMILIES:
            lines += [f"### {m}: final {family.replace('_', ' ')}, {len(seeds)} seeds", "",
                      *_dimension_rows(a, b, seeds, family, tests)]
    worse = sum(p < ALPHA and up for p, up in tests)
    adjusted = holm([p for p, _ in tests])
    worse_holm = sum(q < ALPHA and up for q, (_, up) in zip(adjusted, tests, strict=True))
    return lines, worse, worse_holm


def model_pair(first: Path, second: Path, method: str) -> list[str]:
    """The rows of ``first`` against ``second`` for ``method`` (the module docstring)."""
    a, b = complete_runs(first, method), complete_runs(second, method)
    seeds = sorted(set(a) & set(b))
    if len(seeds) < 2:
        raise SystemExit(f"{method}: {len(seeds)} seeds in both {first} and {second}; need 2")
    rows = [f"| measure ({len(seeds)} seeds) | {first} | {second} | ratio second / first: "
            "median (range) | p (two-sided) |", "|---|---|---|---|---|"]
    for name, get in MEASURES.items():
        x, y = [get(a[s]) for s in seeds], [get(b[s]) for s in seeds]
        ratio = [q / p for p, q in zip(x, y, strict=True)]
        rows.append(f"| {name} | {mean_std_cell(x)} | {mean_std_cell(y)} | "
                    f"{statistics.median(ratio):.3g} ({min(ratio):.3g}-{max(ratio):.3g}) | "
                    f"{two_sided(x, y):.2g} |")
    return rows
