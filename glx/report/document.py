"""``report.md`` per system, ``summary.json``, and ``write_report`` that writes them all."""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from glx.config import flatten_config, safe_name
from glx.outputs import DIMENSION_METRICS, SCALAR_METRICS
from glx.report.figures import FigureOptions, captions, write_figures
from glx.report.sweep import DERIVED, Group, Sweep
from glx.report.tables import TITLES, final_table, scalar_table, time_table, write_csvs
from glx.report.trajectories import reach_rows, trajectory_figure


@dataclass(frozen=True)
class PathsChoice:
    """What the trajectory figure draws: a seed (default: the smallest), an iteration
    (default: 1) and two box coordinates (default: the system's projection)."""

    seed: int | None = None
    iteration: int | None = None
    projection: tuple[str, str] | None = None


def jobs_section(sweep: Sweep, system: str | None) -> list[str]:
    """How many jobs are complete, incomplete and failed, and why each is not complete."""
    done = sweep.jobs("complete", system)
    incomplete, failed = sweep.jobs("incomplete", system), sweep.jobs("failed", system)
    lines = [f"Jobs: {len(done)} complete, {len(incomplete)} incomplete, {len(failed)} failed "
             "(only complete runs enter the tables and figures)."]
    for run in incomplete + failed:
        lines.append(f"- {run.status}: `{run.path.relative_to(sweep.root)}` — {run.message}")
    return lines


def _derived(groups: list[Group]) -> list[str]:
    """Settings the systems worked out themselves, listed once (they name no group)."""
    values: dict[str, set[str]] = {}
    for g in groups:
        for run in g.runs:
            for key, value in flatten_config(run.tree).items():
                if key.startswith(DERIVED):
                    values.setdefault(key, set()).add(json.dumps(value))
    return [f"- `{k}` = {', '.join(sorted(v))}" for k, v in sorted(values.items())]


def _paths_section(groups: list[Group], fmt: str, figure: bool) -> list[str]:
    rows = reach_rows(groups)
    if not rows and not figure:
        return []
    lines = ["## Where the methods went", ""]
    if rows:
        lines += ["Targets (x* of eqs. 10 and 12, x̄0 of eq. 17) and informative segments, "
                  "over all iterations and seeds: how close the executed rollout came to the "
                  "target, and how far the model's predicted state at the segment's start was "
                  "from the true one (distances in box half-widths).", "", *rows, ""]
    if figure:
        lines += ["Planned against executed paths of one seed and iteration (solid: the true "
                  "system; dashed: the planning model's mean rollout of the same actions; "
                  "dotted: the method's own planned segment; ×: the target).", "",
                  f"![trajectories](trajectories.{fmt})", ""]
    return lines


def system_report(sweep: Sweep, system: str, opts: FigureOptions,
                  trajectories: bool = False) -> str:
    """``report.md`` of one system."""
    groups, dims, names = sweep.groups[system], sweep.dims(system), sweep.labels(system)
    fmt = opts.formats[0]
    caption = captions(groups, opts.band)
    lines = [f"# {system}", "", *jobs_section(sweep, system), "",
             "Groups (complete runs with equal settings, seeds aside): "
             + "; ".join(f"**{g.label}** ({len(g.runs)} seed{'s' * (len(g.runs) > 1)})"
                         for g in groups) + ".", ""]
    derived = _derived(groups)
    if derived:
        lines += ["Settings the system worked out itself (the same settings give the same "
                  "values):", "", *derived, ""]
    later = sweep.later.get(system, {})
    if later:
        lines += ["Settings glx gained after some of these runs, at their defaults wherever "
                  "they are set (a default keeps what glx did before: the older runs lack at "
                  "most the records a setting adds), so they name no group: "
                  + ", ".join(f"`{k}` = {json.dumps(v)}" for k, v in later.items()) + ".", ""]
    if opts.mark is not None:
        lines += [f"Iteration {opts.mark[0]} is marked in the figures: {opts.mark[1]}.", ""]
    lines += ["Tables: mean ± standard deviation over seeds at the final iteration. "
              f"Figures: {caption}.", ""]
    for family in DIMENSION_METRICS:
        lines += [f"## {TITLES[family][0]}", "", *final_table(groups, family, dims, names), "",
                  f"![{family}]({family}.{fmt})", ""]
    lines += _paths_section(groups, fmt, trajectories)
    lines += [f"## {TITLES['exploration_ratio'][0]} and {TITLES['entropy_sum'][0].lower()}", "",
              *scalar_table(groups), "", *(f"![{t}]({t}.{fmt})\n" for t in SCALAR_METRICS),
              "## Time per run (the paper's Table 2)", "",
              "In-loop: the sum of the fit, plan, execute and evaluate phases over all "
              "iterations; run: from the start of `glx.run` to its last record (building "
              "the system and evaluation data included, Python start-up not); mean ± std "
              "over seeds.", "", *time_table(groups), ""]
    return "\n".join(lines)


def system_dir(sweep: Sweep, out: str | Path, system: str) -> Path:
    """Where ``write_report`` puts one system's files: ``out``, or ``out/<system>``."""
    return Path(out) / safe_name(system) if len(sweep.groups) > 1 else Path(out)


def _summary(sweep: Sweep, system: str) -> dict[str, Any]:
    dims = sweep.dims(system)
    tags = [f"{f}/{d}" for f in DIMENSION_METRICS for d in dims] + list(SCALAR_METRICS)
    return {g.label: {
        "method": g.method, "seeds": len(g.runs), "iteration": g.iterations[-1],
        "settings": g.settings, "runs": [str(r.path.relative_to(sweep.root)) for r in g.runs],
        "final": {t: dict(zip(("mean", "std"), (m[-1], s[-1]), strict=True))
                  for t in tags for m, s in [g.mean_std(t)]},
    } for g in sweep.groups[system]}


def write_report(sweep: Sweep, out: str | Path, opts: FigureOptions | None = None,
                 plots: bool = True, paths: PathsChoice | None = None) -> list[Path]:
    """Write every system's report, CSVs and figures, and ``summary.json``.

    Args:
        paths: which seed, iteration and projection the trajectory figure draws
            (default: the smallest seed, iteration 1, the system's projection).
    """
    out, opts, paths = Path(out), opts or FigureOptions(), paths or PathsChoice()
    written: list[Path] = []
    summary: dict[str, Any] = {}
    for system, groups in sweep.groups.items():
        where = system_dir(sweep, out, system)
        where.mkdir(parents=True, exist_ok=True)
        drawn: list[Path] = []
        if plots:
            drawn = write_figures(groups, sweep.dims(system), sweep.units(system),
                                  sweep.labels(system), where, opts)
            desc = sweep.description(system)
            if desc is not None and desc.box_names:
                drawn += trajectory_figure(groups, desc, where, opts, paths.seed,
                                           paths.iteration, paths.projection)
        has_paths = any(p.stem == "trajectories" for p in drawn)
        (where / "report.md").write_text(system_report(sweep, system, opts, has_paths))
        written += [where / "report.md", *write_csvs(groups, sweep.dims(system), where), *drawn]
        summary[system] = _summary(sweep, system)
    summary["jobs"] = {status: [{"run": str(r.path.relative_to(sweep.root)),
                                 "system": r.system, "message": r.message}
                                for r in sweep.jobs(status)]
                       for status in ("incomplete", "failed")}
    out.mkdir(parents=True, exist_ok=True)
    (out / "summary.json").write_text(json.dumps(summary, indent=1))
    return [*written, out / "summary.json"]
