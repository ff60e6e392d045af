"""A sweep's runs as the paper's figures and tables.

    python -m glx.report SWEEP_DIR [--out DIR] [--mark ITERATION:TEXT] [--no-plots]

Every directory under ``SWEEP_DIR`` that holds a run's ``config.yaml`` (glx's own,
or Hydra's ``.hydra/config.yaml`` for a job that never started) is a job: complete
(its ``metrics.jsonl`` reaches ``n_iter``), incomplete (stopped, or still running)
or failed (no record, and its log names an error, which the report quotes). Complete runs are
grouped by system (``system_name``), then by every setting that differs between
the runs (seed aside), each named in the group's label; incomplete and failed jobs
are listed, never averaged. Per system the report writes, under ``--out``
(default ``SWEEP_DIR``) ``/<system>/`` when the sweep holds several systems:

* ``report.md``: the jobs, the final-iteration tables (mean ± std over seeds) and
  the running times per run (the paper's Table 2);
* ``final.csv`` (one row per group, metric and dimension), ``curves.csv`` (the
  same per iteration), ``times.csv``;
* figures like the paper's Figs. 2-15: ``onestep_rmse.png``, ``onestep_mape.png``,
  ``longterm_rmse.png``, ``longterm_mape.png`` (a panel per state dimension, in
  state order), ``exploration_ratio.png``, ``entropy_sum.png``.

``summary.json`` holds every system's groups. The notebook
``notebooks/reproduce_figures.ipynb`` uses the same functions (``load_sweep``,
``write_report``).
"""

from __future__ import annotations

import argparse
import csv
import json
import math
import statistics
import textwrap
from collections import defaultdict
from dataclasses import dataclass, field
from functools import cached_property
from pathlib import Path
from typing import Any

from omegaconf import OmegaConf

from glx.logging import PHASES, flatten_config, read_metrics

FAMILIES = {  # metric family -> (figure title, y label; the unit is the dimension's)
    "onestep_rmse": ("One-step prediction RMSE (eq. 20)", "RMSE"),
    "onestep_mape": ("One-step prediction MAPE (eq. 21)", "MAPE (fraction)"),
    "longterm_rmse": ("Long-term prediction RMSE (eq. 23)", "RMSE"),
    "longterm_mape": ("Long-term prediction MAPE (eq. 24)", "MAPE (fraction)"),
}
SCALARS = {
    "exploration_ratio": ("Exploration ratio (eq. 25)", "visited cells / all cells"),
    "entropy_sum": ("Entropy sum of each iteration's rollout (eq. 26)", "nats"),
}
# glx's methods in the order the report lists them (the baseline first)
METHOD_ORDER = ("random", "sepa", "info", "glob", "iglob")
# settings that never split a group: the seed is what a group averages over; the
# rest change how a run is executed, not what it computes
NOT_SETTINGS = ("seed", "resume", "progress", "torch_threads")
# copies of other settings in a resolved config
COPIES = ("horizons.", "method.planner.")


@dataclass
class Run:
    """One job of a sweep."""

    path: Path
    tree: dict[str, Any]               # its config (resolved where glx wrote it)
    records: list[dict[str, Any]]
    status: str                        # complete | incomplete | failed
    message: str = ""

    @cached_property
    def config(self) -> dict[str, Any]:
        """The settings, flattened: ``{"model.fit_starts": 3, ...}``."""
        return flatten_config(self.tree)

    @property
    def system(self) -> str:
        return str(self.config.get("system_name") or self.config.get("system._target_", "?"))

    @property
    def method(self) -> str:
        return str(self.config.get("method._target_", "?")).rsplit(".", 1)[-1].lower()


@dataclass
class Group:
    """Complete runs of one system with equal settings (seeds aside)."""

    system: str
    label: str
    settings: dict[str, Any]           # the settings that tell this group from the others
    runs: list[Run] = field(default_factory=list)

    @property
    def iterations(self) -> list[int]:
        return [int(r["iteration"]) for r in self.runs[0].records]

    @property
    def samples(self) -> list[float]:
        """The number of samples at each iteration, mean over the runs."""
        return [statistics.fmean(r.records[k]["n_samples"] for r in self.runs)
                for k in range(len(self.iterations))]

    def series(self, tag: str) -> list[list[float]]:
        """``tag`` ("onestep_rmse/theta", "exploration_ratio") per run, per iteration."""
        return [[_get(r, tag) for r in run.records] for run in self.runs]

    def mean_std(self, tag: str) -> tuple[list[float], list[float]]:
        per_iter = list(zip(*self.series(tag), strict=True))
        return [statistics.fmean(v) for v in per_iter], [_std(v) for v in per_iter]


@dataclass
class Sweep:
    """The jobs under a directory, and their complete runs grouped per system."""

    root: Path
    runs: list[Run]
    groups: dict[str, list[Group]]     # system -> groups
    dims: dict[str, list[str]]         # system -> GP-state dimensions, in state order
    units: dict[str, dict[str, str]]   # system -> dimension -> unit

    def jobs(self, status: str, system: str | None = None) -> list[Run]:
        return [r for r in self.runs if r.status == status
                and (system is None or r.system == system)]


def _get(record: dict[str, Any], tag: str) -> float:
    value: Any = record
    for part in tag.split("/"):
        value = value[part]
    return float(value)


def _std(values: Any) -> float:
    return statistics.stdev(values) if len(values) > 1 else 0.0


def _config(run_dir: Path) -> dict[str, Any]:
    # glx's own (resolved) copy, else Hydra's, whose resolvers may need Hydra itself
    for path in (run_dir / "config.yaml", run_dir / ".hydra" / "config.yaml"):
        if path.is_file():
            cfg = OmegaConf.load(path)
            try:
                return OmegaConf.to_container(cfg, resolve=True)
            except Exception:
                return OmegaConf.to_container(cfg, resolve=False)
    return {}


def _error(run_dir: Path) -> str | None:
    """The last error line of a job's log (Hydra writes ``<job name>.log``), if any."""
    errors = [ln.strip() for log in sorted(run_dir.glob("*.log"))
              for ln in log.read_text(errors="replace").splitlines() if "error" in ln.lower()]
    return errors[-1][:300] if errors else None


def job(run_dir: Path) -> Run:
    """The job in ``run_dir``: its config, records and status (see the module)."""
    config = _config(run_dir)
    try:
        records = read_metrics(run_dir / "metrics.jsonl") if (
            run_dir / "metrics.jsonl").is_file() else []
    except ValueError:  # a line cut short by a kill
        records = []
    if not records:
        error = _error(run_dir)
        if error is not None:
            return Run(run_dir, config, [], "failed", error)
        return Run(run_dir, config, [], "incomplete", "no iteration recorded (still running, "
                   "or stopped before its first iteration)")
    last, n_iter = int(records[-1]["iteration"]), int(config.get("n_iter", 0))
    if last < n_iter:
        return Run(run_dir, config, records, "incomplete",
                   f"{last} of {n_iter} iterations (stopped, or still running)")
    return Run(run_dir, config, records, "complete")


def _label(method: str, settings: dict[str, Any]) -> str:
    extra = ", ".join(f"{k}={v}" for k, v in sorted(settings.items()) if k != "method._target_")
    return f"{method} ({extra})" if extra else method


def _group(runs: list[Run]) -> list[Group]:
    """Group one system's complete runs by every setting that differs (seed aside)."""
    def settings(run: Run) -> dict[str, Any]:
        return {k: v for k, v in run.config.items()
                if k not in NOT_SETTINGS and not k.startswith(COPIES)}

    every = [settings(r) for r in runs]
    keys = sorted({k for s in every for k in s})
    by_method: dict[str, list[dict[str, Any]]] = defaultdict(list)
    for r, s in zip(runs, every, strict=True):
        by_method[r.method].append(s)

    def varies(key: str, among: list[dict[str, Any]]) -> bool:
        return len({json.dumps(s.get(key), sort_keys=True) for s in among}) > 1

    # a method's own keys (method.M, ...) differ between methods by design: name
    # them only where they differ between runs of one method
    shown = [k for k in keys if (varies(k, every) and not k.startswith("method."))
             or any(varies(k, same) for same in by_method.values())]
    groups: dict[str, Group] = {}
    for r, s in zip(runs, every, strict=True):
        named = {k: s.get(k) for k in shown}
        label = _label(r.method, named)
        groups.setdefault(label, Group(r.system, label, named)).runs.append(r)
    return sorted(groups.values(), key=lambda g: (
        METHOD_ORDER.index(g.runs[0].method) if g.runs[0].method in METHOD_ORDER
        else len(METHOD_ORDER), g.label))


def _dims_and_units(runs: list[Run]) -> tuple[list[str], dict[str, str]]:
    """State order and units from the system itself, else from the records' order."""
    dims = list(runs[0].records[-1]["onestep_rmse"])
    try:
        from hydra.utils import instantiate

        system = instantiate(OmegaConf.create(runs[0].tree["system"]))
    except Exception:  # the system cannot be built here (e.g. its MJCF file is elsewhere)
        return dims, {}
    return list(system.feature_names), dict(zip(system.feature_names, system.feature_units,
                                                strict=False))


def load_sweep(root: str | Path) -> Sweep:
    """The jobs under ``root`` (a sweep dir, or a parent of several)."""
    root = Path(root)
    dirs = {p.parent.parent if p.parent.name == ".hydra" else p.parent
            for p in root.rglob("config.yaml")}
    runs = [job(d) for d in sorted(dirs)]
    groups, dims, units = {}, {}, {}
    for system in sorted({r.system for r in runs if r.status == "complete"}):
        done = [r for r in runs if r.status == "complete" and r.system == system]
        groups[system] = _group(done)
        dims[system], units[system] = _dims_and_units(done)
    return Sweep(root, runs, groups, dims, units)


# ---------------------------------------------------------------- tables
def _cell(mean: float, std: float) -> str:
    return f"{mean:.4g} ± {std:.2g}"


def in_loop_seconds(run: Run, up_to: int | None = None) -> float:
    """A run's in-loop time: its fit, plan, execute and evaluate phases, summed (over
    the iterations up to ``up_to``; default all)."""
    return sum(float(r["time"].get(p, 0.0)) for r in run.records for p in PHASES
               if up_to is None or r["iteration"] <= up_to)


def final_table(groups: list[Group], family: str, dims: list[str]) -> list[str]:
    """Markdown rows: one per group, the final iteration's mean ± std per dimension."""
    rows = ["| group | seeds | iteration (samples) | " + " | ".join(dims) + " |",
            "|---|---|---|" + "---|" * len(dims)]
    for g in groups:
        cells = []
        for d in dims:
            m, s = g.mean_std(f"{family}/{d}")
            cells.append(_cell(m[-1], s[-1]))
        n = g.samples[-1]
        rows.append(f"| {g.label} | {len(g.runs)} | {g.iterations[-1]} ({n:.0f}) | "
                    + " | ".join(cells) + " |")
    return rows


def scalar_table(groups: list[Group]) -> list[str]:
    rows = ["| group | seeds | " + " | ".join(SCALARS) + " |", "|---|---|" + "---|" * len(SCALARS)]
    for g in groups:
        cells = [_cell(g.mean_std(t)[0][-1], g.mean_std(t)[1][-1]) for t in SCALARS]
        rows.append(f"| {g.label} | {len(g.runs)} | " + " | ".join(cells) + " |")
    return rows


def time_rows(groups: list[Group]) -> list[dict[str, Any]]:
    """Per group: mean ± std per run of the in-loop time, run time and phases; peak RSS."""
    out = []
    for g in groups:
        row: dict[str, Any] = {"group": g.label, "seeds": len(g.runs)}
        values = {"in_loop_s": [in_loop_seconds(r) for r in g.runs]}
        walls = [r.records[-1].get("wall_s") for r in g.runs]
        if all(w is not None for w in walls):
            values["run_s"] = walls
        for p in PHASES:
            values[f"{p}_s"] = [sum(float(x["time"].get(p, 0.0)) for x in r.records)
                                for r in g.runs]
        for k, v in values.items():
            row[k] = (statistics.fmean(v), _std(v))
        row["peak_rss_mb"] = max(float(x.get("peak_rss_mb", 0.0)) for r in g.runs
                                 for x in r.records)
        out.append(row)
    return out


def time_table(groups: list[Group]) -> list[str]:
    rows = ["| group | seeds | in-loop s | run s | fit s | plan s | execute s | evaluate s "
            "| peak RSS MB |", "|---|---|---|---|---|---|---|---|---|"]
    for t in time_rows(groups):
        cells = [_cell(*t[k]) if k in t else "-" for k in
                 ("in_loop_s", "run_s", *(f"{p}_s" for p in PHASES))]
        rows.append(f"| {t['group']} | {t['seeds']} | " + " | ".join(cells)
                    + f" | {t['peak_rss_mb']:.0f} |")
    return rows


def _write_csvs(groups: list[Group], dims: list[str], out: Path) -> None:
    tags = [(f, d) for f in FAMILIES for d in dims] + [(t, "") for t in SCALARS]
    with (out / "final.csv").open("w", newline="") as fh, \
            (out / "curves.csv").open("w", newline="") as fc:
        final, curves = csv.writer(fh), csv.writer(fc)
        final.writerow(["group", "seeds", "iteration", "n_samples", "metric", "dimension",
                        "mean", "std"])
        curves.writerow(["group", "seeds", "iteration", "n_samples", "metric", "dimension",
                         "mean", "std"])
        for g in groups:
            n = g.samples
            for family, d in tags:
                mean, std = g.mean_std(f"{family}/{d}" if d else family)
                final.writerow([g.label, len(g.runs), g.iterations[-1], n[-1], family, d,
                                mean[-1], std[-1]])
                for i, it in enumerate(g.iterations):
                    curves.writerow([g.label, len(g.runs), it, n[i], family, d, mean[i], std[i]])
    rows = time_rows(groups)
    with (out / "times.csv").open("w", newline="") as fh:
        w = csv.writer(fh)
        keys = [k for k in rows[0] if k not in ("group", "seeds", "peak_rss_mb")]
        w.writerow(["group", "seeds", *(f"{k}_{s}" for k in keys for s in ("mean", "std")),
                    "peak_rss_mb"])
        for t in rows:
            w.writerow([t["group"], t["seeds"], *(x for k in keys for x in t.get(k, ("", ""))),
                        t["peak_rss_mb"]])


# ---------------------------------------------------------------- figures
def _seeds_text(groups: list[Group]) -> str:
    ks = sorted({len(g.runs) for g in groups})
    k = str(ks[0]) if len(ks) == 1 else f"{ks[0]}-{ks[-1]}"
    return f"mean ± std over {k} seeds (line: mean; band: ±1 std, cut at a log axis)"


def plot(groups: list[Group], dims: list[str], units: dict[str, str], out: Path,
         system: str, mark: tuple[int, str] | None = None) -> list[Path]:
    """The paper's figures for one system's groups; returns the files written."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    panels = {f: [(f"{f}/{d}", d) for d in dims] for f in FAMILIES}
    panels.update({t: [(t, "")] for t in SCALARS})
    titles = {**FAMILIES, **SCALARS}
    paths = []
    for name, tags in panels.items():
        ncols = min(3, len(tags))
        nrows = math.ceil(len(tags) / ncols)
        fig, axes = plt.subplots(nrows, ncols, squeeze=False,
                                 figsize=(max(4.0 * ncols, 6.5),
                                          3.0 * nrows + (0.6 if len(tags) % ncols else 1.0)))
        for ax in axes.flat[len(tags):]:
            ax.set_visible(False)
        for ax, (tag, dim) in zip(axes.flat, tags, strict=False):
            means = []
            for i, g in enumerate(groups):
                x = g.samples
                mean, std = g.mean_std(tag)
                means += mean
                line, = ax.plot(x, mean, marker="o", ms=3, lw=1.4, label=g.label,
                                color=f"C{i}")
                lo = [m - s for m, s in zip(mean, std, strict=True)]
                hi = [m + s for m, s in zip(mean, std, strict=True)]
                ax.fill_between(x, lo, hi, color=line.get_color(), alpha=0.15, lw=0)
            positive = [m for m in means if m > 0]
            if name not in SCALARS or name == "exploration_ratio":
                if positive and len(positive) == len(means) and max(positive) > 10 * min(
                        positive):
                    ax.set_yscale("log")
                    ax.set_ylim(bottom=min(positive) / 2)
            g0 = groups[0]
            xs = g0.samples
            ax.set_xticks(xs, [f"{x:.0f}" for x in xs])
            top = ax.secondary_xaxis("top")
            top.set_xticks(xs, [str(i) for i in g0.iterations])
            top.set_xlabel("iteration", fontsize=8)
            top.tick_params(labelsize=7)
            ax.tick_params(labelsize=7, axis="x", rotation=45 if len(xs) > 6 else 0)
            ax.set_xlabel("number of samples", fontsize=8)
            unit = units.get(dim, "")
            ylabel = titles[name][1] if name in SCALARS else (
                f"{titles[name][1]} [{unit}]" if unit and "RMSE" in titles[name][1]
                else titles[name][1])
            ax.set_ylabel(ylabel, fontsize=8)
            if dim:
                ax.set_title(dim, fontsize=9)
            if mark is not None and mark[0] in g0.iterations:
                ax.axvline(xs[g0.iterations.index(mark[0])], color="0.4", ls=":", lw=1)
        handles, labels = axes.flat[0].get_legend_handles_labels()
        if mark is not None:
            handles.append(matplotlib.lines.Line2D([], [], color="0.4", ls=":"))
            labels.append(mark[1])
        spare = [ax for ax in axes.flat[len(tags):]]
        if spare:  # the legend takes the first empty panel
            spare[0].set_visible(True)
            spare[0].axis("off")
            spare[0].legend(handles, labels, loc="center", fontsize=9, frameon=False)
            bottom = 0.0
        else:
            fig.legend(handles, labels, loc="lower center", ncol=min(len(labels), 6),
                       fontsize=8, frameon=False)
            bottom = 0.5 / (3.0 * nrows + 0.9)
        title = f"{titles[name][0]}, {system}: {_seeds_text(groups)}"
        fig.suptitle(textwrap.fill(title, int(fig.get_figwidth() * 13)), fontsize=10)
        fig.tight_layout(rect=(0, bottom, 1, 0.95))
        path = out / f"{name}.png"
        fig.savefig(path, dpi=90)
        plt.close(fig)
        paths.append(path)
    return paths


# ---------------------------------------------------------------- report
def _jobs_section(sweep: Sweep, system: str | None) -> list[str]:
    done = sweep.jobs("complete", system)
    incomplete, failed = sweep.jobs("incomplete", system), sweep.jobs("failed", system)
    lines = [f"Jobs: {len(done)} complete, {len(incomplete)} incomplete, {len(failed)} failed "
             "(only complete runs enter the tables and figures)."]
    for run in incomplete + failed:
        lines.append(f"- {run.status}: `{run.path.relative_to(sweep.root)}` — {run.message}")
    return lines


def system_report(sweep: Sweep, system: str, mark: tuple[int, str] | None = None) -> str:
    """``report.md`` of one system."""
    groups, dims = sweep.groups[system], sweep.dims[system]
    lines = [f"# {system}", "", *_jobs_section(sweep, system), "",
             "Groups (complete runs with equal settings, seeds aside): "
             + "; ".join(f"**{g.label}** ({len(g.runs)} seeds)" for g in groups) + ".", ""]
    if mark is not None:
        lines += [f"Iteration {mark[0]} is marked in the figures: {mark[1]}.", ""]
    for family, (title, _) in FAMILIES.items():
        lines += [f"## {title}, final iteration", "", f"{_seeds_text(groups)}.", "",
                  *final_table(groups, family, dims), "", f"![{family}]({family}.png)", ""]
    lines += ["## Exploration ratio (eq. 25) and entropy sum (eq. 26), final iteration", "",
              *scalar_table(groups), "", "![exploration_ratio](exploration_ratio.png)", "",
              "![entropy_sum](entropy_sum.png)", "",
              "## Time per run (the paper's Table 2)", "",
              "In-loop: the sum of the fit, plan, execute and evaluate phases over all "
              "iterations; run: from the start of `glx.run` to its last record (building "
              "the system and evaluation data included, Python start-up not); mean ± std "
              "over seeds.", "", *time_table(groups), ""]
    return "\n".join(lines)


def system_dir(sweep: Sweep, out: str | Path, system: str) -> Path:
    """Where ``write_report`` puts one system's files: ``out``, or ``out/<system>``."""
    name = system.replace("/", "_").replace(":", "_")
    return Path(out) / name if len(sweep.groups) > 1 else Path(out)


def write_report(sweep: Sweep, out: str | Path, mark: tuple[int, str] | None = None,
                 plots: bool = True) -> list[Path]:
    """Write every system's report, CSVs and figures, and ``summary.json``."""
    out = Path(out)
    written = []
    summary: dict[str, Any] = {}
    for system, groups in sweep.groups.items():
        where = system_dir(sweep, out, system)
        where.mkdir(parents=True, exist_ok=True)
        (where / "report.md").write_text(system_report(sweep, system, mark))
        _write_csvs(groups, sweep.dims[system], where)
        written += [where / n for n in ("report.md", "final.csv", "curves.csv", "times.csv")]
        if plots:
            written += plot(groups, sweep.dims[system], sweep.units[system], where, system,
                            mark)
        summary[system] = {g.label: {
            "seeds": len(g.runs), "iteration": g.iterations[-1], "settings": g.settings,
            "runs": [str(r.path.relative_to(sweep.root)) for r in g.runs],
            "final": {t: dict(zip(("mean", "std"), (m[-1], s[-1]), strict=True))
                      for t in [f"{f}/{d}" for f in FAMILIES for d in sweep.dims[system]]
                      + list(SCALARS) for m, s in [g.mean_std(t)]},
        } for g in groups}
    summary["jobs"] = {status: [{"run": str(r.path.relative_to(sweep.root)),
                                 "system": r.system, "message": r.message}
                                for r in sweep.jobs(status)]
                       for status in ("incomplete", "failed")}
    out.mkdir(parents=True, exist_ok=True)
    (out / "summary.json").write_text(json.dumps(summary, indent=1))
    return [*written, out / "summary.json"]


def _mark(text: str) -> tuple[int, str]:
    iteration, _, label = text.partition(":")
    if not iteration.isdigit() or not label:
        raise argparse.ArgumentTypeError(f"--mark {text!r}: expected ITERATION:TEXT, "
                                         "e.g. 4:the paper's Info stops")
    return int(iteration), label


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(prog="python -m glx.report",
                                     description=__doc__.split("\n\n")[0])
    parser.add_argument("sweep_dir", type=Path)
    parser.add_argument("--out", type=Path, default=None, help="default: the sweep dir")
    parser.add_argument("--mark", type=_mark, default=None, metavar="ITERATION:TEXT",
                        help="a dotted line at this iteration in every figure")
    parser.add_argument("--no-plots", action="store_true")
    args = parser.parse_args(argv)
    if not args.sweep_dir.is_dir():
        parser.error(f"sweep_dir {args.sweep_dir} is not a directory")
    sweep = load_sweep(args.sweep_dir)
    if not sweep.runs:
        parser.error(f"no runs (config.yaml) under {args.sweep_dir}")
    if not sweep.groups:
        print("\n".join(_jobs_section(sweep, None)))
        parser.error(f"no complete run under {args.sweep_dir}")
    for path in write_report(sweep, args.out or args.sweep_dir, args.mark,
                             plots=not args.no_plots):
        print(f"wrote {path}")
    print("\n".join(_jobs_section(sweep, None)))


if __name__ == "__main__":
    main()
