"""Did a change cost accuracy? Two sets of study runs of the same seeds, paired.

    python benchmarks/before_after.py BEFORE_RUNS AFTER_RUNS --methods sepa glob iglob \\
        [--title "..."] [--results benchmarks/results/before_after.md]

``BEFORE_RUNS`` and ``AFTER_RUNS`` hold ``<method>_seed<k>`` run dirs (a study's
``results/<system>/runs`` and a copy made before a change). Per method and GP-state
dimension: the final one-step and long-term RMSE, mean ± std over the seeds both
have, the paired after − before difference and its two-sided Wilcoxon signed-rank p;
a dimension is "worse" where after is higher at p < 0.05, and "worse after Holm" where
that holds with Holm's correction over every test of the file (so many tests at 0.05
find about one in twenty by chance).
"""

from __future__ import annotations

import argparse
import statistics
from pathlib import Path

from scipy.stats import wilcoxon
from scoring import complete_runs

from glx.report.tables import mean_std_cell

FAMILIES = ("onestep_rmse", "longterm_rmse")


def finals(runs: Path, method: str) -> dict[int, dict[str, dict[str, float]]]:
    """``{seed: {family: the final record's values}}`` of the complete runs."""
    return {s: {f: getattr(r[-1], f) for f in FAMILIES}
            for s, r in complete_runs(runs, method).items()}


def holm(pvalues: list[float]) -> list[float]:
    """Holm-Bonferroni adjusted p-values (the same order)."""
    order = sorted(range(len(pvalues)), key=pvalues.__getitem__)
    adjusted, running = [0.0] * len(pvalues), 0.0
    for rank, i in enumerate(order):
        running = max(running, min(1.0, (len(pvalues) - rank) * pvalues[i]))
        adjusted[i] = running
    return adjusted


def compare(before: Path, after: Path, methods: list[str]) -> tuple[list[str], int, int]:
    tests: list[tuple[float, bool]] = []
    lines, worse = [], 0
    for m in methods:
        a, b = finals(before, m), finals(after, m)
        seeds = sorted(set(a) & set(b))
        if len(seeds) < 2:
            continue
        for family in FAMILIES:
            dims = list(a[seeds[0]][family])
            lines += [f"### {m}: final {family.replace('_', ' ')}, {len(seeds)} seeds", "",
                      "| | " + " | ".join(dims) + " |", "|---|" + "---|" * len(dims)]
            cells = {"before": [], "after": [], "after − before": [], "p (two-sided)": [],
                     "worse": []}
            for d in dims:
                x = [a[s][family][d] for s in seeds]
                y = [b[s][family][d] for s in seeds]
                diff = [q - p for p, q in zip(x, y, strict=True)]
                p = float(wilcoxon(diff).pvalue) if any(diff) else 1.0
                bad = p < 0.05 and statistics.median(diff) > 0
                worse += bad
                tests.append((p, statistics.median(diff) > 0))
                cells["before"].append(mean_std_cell(x))
                cells["after"].append(mean_std_cell(y))
                cells["after − before"].append(mean_std_cell(diff))
                cells["p (two-sided)"].append(f"{p:.2g}")
                cells["worse"].append("**yes**" if bad else "no")
            lines += [f"| {k} | " + " | ".join(v) + " |" for k, v in cells.items()] + [""]
    adjusted = holm([p for p, _ in tests])
    worse_holm = sum(q < 0.05 and up for q, (_, up) in zip(adjusted, tests, strict=True))
    return lines, worse, worse_holm


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("before", type=Path)
    parser.add_argument("after", type=Path)
    parser.add_argument("--methods", nargs="+", required=True)
    parser.add_argument("--title", default="Accuracy before and after")
    parser.add_argument("--results", type=Path, required=True)
    args = parser.parse_args()
    lines, worse, worse_holm = compare(args.before, args.after, args.methods)
    text = [f"## {args.title}", "",
            f"`python benchmarks/before_after.py {args.before} {args.after} --methods "
            f"{' '.join(args.methods)}`: {worse} dimension(s) worse after at two-sided "
            f"Wilcoxon p < 0.05 with a higher median; {worse_holm} with Holm's correction "
            "over all the tests below.", "", *lines]
    args.results.parent.mkdir(parents=True, exist_ok=True)
    mode = "a" if args.results.exists() else "w"
    with args.results.open(mode) as fh:
        fh.write("\n".join(text) + "\n")
    print("\n".join(text))


if __name__ == "__main__":
    main()
