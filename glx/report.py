"""Aggregate a sweep's run dirs into tables and figures.

    python -m glx.report outputs/multirun/<date>/<time> [--out DIR]

Groups runs by (system, method, model options), and writes ``summary.md`` (final
metrics, mean ± std over seeds), ``summary.json`` and one figure per metric
family over iterations (``<metric>.png``).
"""

from __future__ import annotations

import argparse
import json
import statistics
from collections import defaultdict
from pathlib import Path
from typing import Any

from omegaconf import OmegaConf

from glx.logging import flatten, read_metrics

FAMILIES = ("onestep_rmse", "onestep_mape", "longterm_rmse", "longterm_mape")


def _group_key(cfg) -> str:
    system = cfg.get("system_name") or cfg.system._target_.rsplit(".", 1)[-1]
    method = cfg.method._target_.rsplit(".", 1)[-1]
    opts = []
    if cfg.model.get("drop_invariant"):
        opts.append("drop_invariant")
    if cfg.model.get("target", "next") != "next":
        opts.append(f"target={cfg.model.target}")
    return f"{system}/{method}" + (f" [{', '.join(opts)}]" if opts else "")


def collect(root: str | Path) -> dict[str, list[list[dict[str, Any]]]]:
    """``{group: [records of run 1, records of run 2, ...]}`` for all runs under ``root``."""
    groups: dict[str, list[list[dict[str, Any]]]] = defaultdict(list)
    for metrics in sorted(Path(root).rglob("metrics.jsonl")):
        # written by run() itself; Hydra's copy for runs made before that
        cfg_path = next((p for p in (metrics.parent / "config.yaml",
                                     metrics.parent / ".hydra" / "config.yaml") if p.exists()),
                        None)
        if cfg_path is None:
            continue
        records = read_metrics(metrics)
        if records:
            groups[_group_key(OmegaConf.load(cfg_path))].append(records)
    return dict(groups)


def _mean_std(values: list[float]) -> tuple[float, float]:
    return statistics.fmean(values), (statistics.stdev(values) if len(values) > 1 else 0.0)


def summarise(groups: dict[str, list[list[dict[str, Any]]]]) -> dict[str, dict[str, Any]]:
    """Final-iteration metrics per group: ``{group: {tag: (mean, std), "runs": n}}``."""
    out: dict[str, dict[str, Any]] = {}
    for key, runs in groups.items():
        n_last = min(r[-1]["iteration"] for r in runs)
        finals = [flatten(next(x for x in r if x["iteration"] == n_last)) for r in runs]
        tags = sorted(set.intersection(*(set(f) for f in finals)))
        out[key] = {"runs": len(runs), "iteration": n_last,
                    **{t: _mean_std([f[t] for f in finals]) for t in tags}}
    return out


def markdown(summary: dict[str, dict[str, Any]], tags: list[str] | None = None) -> str:
    """A table with one row per group and one column per tag (mean ± std)."""
    if not summary:
        return "no runs found\n"
    first = next(iter(summary.values()))
    tags = tags or ["exploration_ratio", "entropy_sum"] + sorted(
        t for t in first if t.startswith(("onestep_rmse/", "longterm_rmse/")))
    lines = ["| group | runs | " + " | ".join(tags) + " |",
             "|---|---|" + "---|" * len(tags)]
    for key, s in sorted(summary.items()):
        cells = [f"{s[t][0]:.4g} ± {s[t][1]:.2g}" if t in s else "-" for t in tags]
        lines.append(f"| {key} | {s['runs']} | " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def plot(groups: dict[str, list[list[dict[str, Any]]]], out: Path) -> list[Path]:
    """One figure per metric family: a panel per state dimension, mean ± std over runs."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    paths = []
    flat = {key: [{r["iteration"]: flatten(r) for r in records} for records in runs]
            for key, runs in groups.items()}
    all_tags = {t for runs in flat.values() for run in runs for rec in run.values() for t in rec}
    for family in (*FAMILIES, "exploration_ratio", "entropy_sum"):
        tags = sorted(t for t in all_tags if t == family or t.startswith(family + "/"))
        if not tags:
            continue
        fig, axes = plt.subplots(1, len(tags), figsize=(3.2 * len(tags), 2.8), squeeze=False)
        for ax, tag in zip(axes[0], tags, strict=True):
            for key, runs in sorted(flat.items()):
                # iterations every run of the group has, matched by number
                its = sorted(set.intersection(*(set(i for i, rec in run.items() if tag in rec)
                                                for run in runs)))
                if not its:
                    continue
                ms = [_mean_std([run[i][tag] for run in runs]) for i in its]
                ax.errorbar(its, [m for m, _ in ms], yerr=[s for _, s in ms], label=key,
                            capsize=2, marker="o", ms=3)
            ax.set_title(tag, fontsize=9)
            ax.set_xlabel("iteration")
        axes[0][0].legend(fontsize=6)
        fig.tight_layout()
        path = out / f"{family}.png"
        fig.savefig(path, dpi=110)
        plt.close(fig)
        paths.append(path)
    return paths


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("sweep_dir", type=Path)
    parser.add_argument("--out", type=Path, default=None, help="default: the sweep dir")
    parser.add_argument("--no-plots", action="store_true")
    args = parser.parse_args(argv)
    if not args.sweep_dir.is_dir():
        parser.error(f"sweep_dir {args.sweep_dir} is not a directory")
    out = args.out or args.sweep_dir
    out.mkdir(parents=True, exist_ok=True)
    groups = collect(args.sweep_dir)
    if not groups:
        parser.error(f"no runs (metrics.jsonl + config.yaml) under {args.sweep_dir}")
    summary = summarise(groups)
    (out / "summary.json").write_text(json.dumps(summary, indent=1))
    table = markdown(summary)
    (out / "summary.md").write_text(table)
    print(table)
    if not args.no_plots:
        for p in plot(groups, out):
            print(f"wrote {p}")


if __name__ == "__main__":
    main()
