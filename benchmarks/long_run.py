"""Learning curves of long runs with different models: scores and time per iteration.

    python benchmarks/long_run.py results/cheetah/exact_gp results/cheetah/sgpr \\
        [--out results/cheetah] [--docs docs/performance.md]

Reads each run dir (``glx.outputs``), draws ``curves.png`` (one-step and long-term
score and in-loop seconds per iteration against the number of samples, one line per
run, labelled by its model) and writes ``long_run.md`` beside it; with ``--docs``, the
block ``long-run`` of that page gets the same table.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from glx.outputs import RunDir, reached_the_end
from glx.report.figures import FigureOptions, pyplot_style, save
from glx.study.blocks import write_block


def _label(run: RunDir) -> str:
    cfg = run.config()
    model = str(cfg.get("model", {}).get("_target_", "?")).rsplit(".", 1)[-1]
    extra = f", M = {cfg['model']['n_inducing']}" if "n_inducing" in cfg.get("model", {}) else ""
    return f"{model}{extra}"


def curves(runs: list[RunDir], out: Path) -> list[Path]:
    plt, style = pyplot_style()
    with plt.rc_context(style):
        fig, axes = plt.subplots(1, 3, figsize=(7.5, 2.3), layout="constrained")
        for i, run in enumerate(runs):
            records = run.records()
            n = [r.n_samples for r in records]
            for ax, values in zip(axes, ([r.onestep_score for r in records],
                                         [r.longterm_score for r in records],
                                         [r.in_loop_seconds for r in records]), strict=True):
                ax.plot(n, values, color=f"C{i}", lw=1.2, label=_label(run))
        for ax, title in zip(axes, ("one-step score", "long-term score",
                                    "in-loop s per iteration"), strict=True):
            ax.set_title(title)
            ax.set_xlabel("number of samples")
            ax.set_yscale("log")
            ax.grid(alpha=0.25, lw=0.5)
        handles, labels = axes[0].get_legend_handles_labels()
        fig.legend(handles, labels, loc="upper center", bbox_to_anchor=(0.5, 0.0),
                   ncol=len(labels), frameon=False)
        return save(plt, fig, out, "curves", FigureOptions())


def _num(value: float | None) -> str:
    return "-" if value is None else f"{value:.3g}"


def table(runs: list[RunDir]) -> list[str]:
    rows = ["| model | iterations | samples | in-loop min | slowest iteration s | final one-step "
            "score | final long-term score | peak RSS MB |", "|---|---|---|---|---|---|---|---|"]
    for run in runs:
        r = run.records()
        done = str(r[-1].iteration) if reached_the_end(r, run.n_iter()) else \
            f"{r[-1].iteration} of {run.n_iter()} (stopped)"
        rows.append(f"| {_label(run)} | {done} | {r[-1].n_samples} | "
                    f"{sum(x.in_loop_seconds for x in r) / 60:.1f} | "
                    f"{max(x.in_loop_seconds for x in r):.0f} | {_num(r[-1].onestep_score)} | "
                    f"{_num(r[-1].longterm_score)} | {max(x.peak_rss_mb for x in r):.0f} |")
    return rows


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("runs", type=Path, nargs="+")
    parser.add_argument("--out", type=Path, default=None, help="default: the first run's parent")
    parser.add_argument("--docs", type=Path, default=None,
                        help="the page whose block 'long-run' gets the table")
    args = parser.parse_args()
    runs = [RunDir(p) for p in args.runs if RunDir(p).records()]
    out = args.out or args.runs[0].parent
    out.mkdir(parents=True, exist_ok=True)
    curves(runs, out)
    rows = table(runs)
    (out / "long_run.md").write_text("\n".join(rows) + "\n")
    if args.docs is not None:
        write_block(args.docs, "long-run", rows)
    print("\n".join(rows))


if __name__ == "__main__":
    main()
