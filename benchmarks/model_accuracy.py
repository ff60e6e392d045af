"""Does another model learn as well? Two sets of runs of the same method and seeds, paired.

    python benchmarks/model_accuracy.py results/reacher3/runs results/reacher3/runs_sgpr \\
        --method iglob [--results benchmarks/results/sgpr_accuracy.md]

Per seed both sets hold (``<method>_seed<k>`` run dirs): the final record's one-step and
long-term score (``Record.onestep_score``: the mean over GP-state dimensions of RMSE
divided by the spread of the evaluation's true values) and the in-loop time; the table
gives each side's mean ± std, the per-seed ratio second / first (median and range) and
the two-sided Wilcoxon signed-rank p of the paired difference. Writes (replaces) the
results file.
"""

from __future__ import annotations

import argparse
import statistics
from pathlib import Path

from scipy.stats import wilcoxon
from scoring import complete_runs

from glx.report.tables import mean_std_cell

MEASURES = {"final one-step score": lambda r: r[-1].onestep_score,
            "final long-term score": lambda r: r[-1].longterm_score,
            "in-loop s": lambda r: sum(x.in_loop_seconds for x in r)}


def compare(first: Path, second: Path, method: str) -> list[str]:
    a, b = complete_runs(first, method), complete_runs(second, method)
    seeds = sorted(set(a) & set(b))
    if len(seeds) < 2:
        raise SystemExit(f"{method}: {len(seeds)} seeds in both {first} and {second}; need 2")
    rows = [f"| measure ({len(seeds)} seeds) | {first} | {second} | ratio second / first: "
            "median (range) | p (two-sided) |", "|---|---|---|---|---|"]
    for name, get in MEASURES.items():
        x, y = [get(a[s]) for s in seeds], [get(b[s]) for s in seeds]
        ratio = [q / p for p, q in zip(x, y, strict=True)]
        diff = [q - p for p, q in zip(x, y, strict=True)]
        p = float(wilcoxon(diff).pvalue) if any(diff) else 1.0
        rows.append(f"| {name} | {mean_std_cell(x)} | {mean_std_cell(y)} | "
                    f"{statistics.median(ratio):.3g} ({min(ratio):.3g}-{max(ratio):.3g}) | "
                    f"{p:.2g} |")
    return rows


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("first", type=Path)
    parser.add_argument("second", type=Path)
    parser.add_argument("--method", required=True)
    parser.add_argument("--results", type=Path,
                        default=Path(__file__).parent / "results" / "sgpr_accuracy.md")
    args = parser.parse_args()
    text = ["# One model against another, paired over seeds", "",
            f"`python benchmarks/model_accuracy.py {args.first} {args.second} --method "
            f"{args.method}` (lower scores are better).", "",
            *compare(args.first, args.second, args.method)]
    args.results.write_text("\n".join(text) + "\n")
    print("\n".join(text))


if __name__ == "__main__":
    main()
