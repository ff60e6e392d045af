"""A sweep's numbers as markdown tables and CSV files (one number format per table)."""

from __future__ import annotations

import csv
import statistics
from pathlib import Path
from typing import Any

from glx.outputs import DIMENSION_METRICS, PHASES, SCALAR_METRICS
from glx.report.sweep import Group, Job, std

#: each record family (``DIMENSION_METRICS``, ``SCALAR_METRICS``) -> (title, what its
#: values are); the unit is the dimension's
TITLES = {
    "onestep_rmse": ("One-step prediction RMSE (eq. 20)", "RMSE"),
    "onestep_mape": ("One-step prediction MAPE (eq. 21)", "MAPE (fraction)"),
    "longterm_rmse": ("Long-term prediction RMSE (eq. 23)", "RMSE"),
    "longterm_mape": ("Long-term prediction MAPE (eq. 24)", "MAPE (fraction)"),
    "exploration_ratio": ("Exploration ratio (eq. 25)", "visited cells / all cells"),
    "entropy_sum": ("Entropy sum of each iteration's rollout (eq. 26)", "nats"),
}


def num(value: float) -> str:
    """Every number in glx's tables: three significant digits."""
    return f"{value:.3g}"


def mean_std_cell(values: list[float]) -> str:
    """``mean ± std`` over seeds; a single run's value alone (it has no spread)."""
    if len(values) == 1:
        return num(values[0])
    return f"{num(statistics.fmean(values))} ± {num(std(values))}"


def in_loop_seconds(run: Job, up_to: int | None = None) -> float:
    """A run's in-loop time: its fit, plan, execute and evaluate phases, summed (over
    the iterations up to ``up_to``; default all)."""
    return sum(r.in_loop_seconds for r in run.records if up_to is None or r.iteration <= up_to)


def final_table(groups: list[Group], family: str, dims: list[str],
                names: dict[str, str] | None = None) -> list[str]:
    """Markdown rows: one per group, the final iteration's mean ± std per dimension."""
    names = names or {}
    rows = ["| group | seeds | iteration (samples) | "
            + " | ".join(names.get(d, d) for d in dims) + " |",
            "|---|---|---|" + "---|" * len(dims)]
    for g in groups:
        cells = [mean_std_cell(list(g.final(f"{family}/{d}").values())) for d in dims]
        rows.append(f"| {g.label} | {len(g.runs)} | {g.iterations[-1]} ({g.samples[-1]:.0f}) | "
                    + " | ".join(cells) + " |")
    return rows


def scalar_table(groups: list[Group]) -> list[str]:
    rows = ["| group | seeds | " + " | ".join(SCALAR_METRICS) + " |",
            "|---|---|" + "---|" * len(SCALAR_METRICS)]
    for g in groups:
        cells = [mean_std_cell(list(g.final(t).values())) for t in SCALAR_METRICS]
        rows.append(f"| {g.label} | {len(g.runs)} | " + " | ".join(cells) + " |")
    return rows


def time_rows(groups: list[Group]) -> list[dict[str, Any]]:
    """Per group: each run's in-loop time, run time and phases (lists); peak RSS."""
    out = []
    for g in groups:
        row: dict[str, Any] = {"group": g.label, "seeds": len(g.runs),
                               "in_loop_s": [in_loop_seconds(r) for r in g.runs]}
        walls = [r.records[-1].wall_s for r in g.runs]
        if all(w is not None for w in walls):
            row["run_s"] = walls
        for p in PHASES:
            row[f"{p}_s"] = [sum(float(x.time.get(p, 0.0)) for x in r.records) for r in g.runs]
        row["peak_rss_mb"] = max(float(x.peak_rss_mb or 0.0) for r in g.runs for x in r.records)
        out.append(row)
    return out


TIMED = ("in_loop_s", "run_s", *(f"{p}_s" for p in PHASES))


def time_table(groups: list[Group]) -> list[str]:
    rows = ["| group | seeds | in-loop s | run s | fit s | plan s | execute s | evaluate s "
            "| peak RSS MB |", "|---|---|---|---|---|---|---|---|---|"]
    for t in time_rows(groups):
        cells = [mean_std_cell(t[k]) if k in t else "-" for k in TIMED]
        rows.append(f"| {t['group']} | {t['seeds']} | " + " | ".join(cells)
                    + f" | {num(t['peak_rss_mb'])} |")
    return rows


def write_csvs(groups: list[Group], dims: list[str], out: Path) -> list[Path]:
    """``final.csv`` and ``curves.csv`` (mean and std per group, metric, dimension and
    iteration) and ``times.csv``; returns the files written."""
    tags = [(f, d) for f in DIMENSION_METRICS for d in dims] + [(t, "") for t in SCALAR_METRICS]
    header = ["group", "seeds", "iteration", "n_samples", "metric", "dimension", "mean", "std"]
    with (out / "final.csv").open("w", newline="") as fh, \
            (out / "curves.csv").open("w", newline="") as fc:
        final, curves = csv.writer(fh), csv.writer(fc)
        final.writerow(header)
        curves.writerow(header)
        for g in groups:
            n = g.samples
            for family, d in tags:
                mean, sd = g.mean_std(f"{family}/{d}" if d else family)
                final.writerow([g.label, len(g.runs), g.iterations[-1], n[-1], family, d,
                                mean[-1], sd[-1]])
                for i, it in enumerate(g.iterations):
                    curves.writerow([g.label, len(g.runs), it, n[i], family, d, mean[i], sd[i]])
    rows = time_rows(groups)
    with (out / "times.csv").open("w", newline="") as fh:
        w = csv.writer(fh)
        keys = [k for k in TIMED if any(k in t for t in rows)]  # empty where a group lacks one
        w.writerow(["group", "seeds", *(f"{k}_{s}" for k in keys for s in ("mean", "std")),
                    "peak_rss_mb"])
        for t in rows:
            w.writerow([t["group"], t["seeds"],
                        *(x for k in keys for x in ((statistics.fmean(t[k]), std(t[k]))
                                                    if k in t else ("", ""))),
                        t["peak_rss_mb"]])
    return [out / "final.csv", out / "curves.csv", out / "times.csv"]
