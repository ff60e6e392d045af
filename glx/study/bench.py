"""The benchmark's page: the ``leaderboard`` block of ``docs/benchmark.md``, its figures
(curves per task, the ranks) and the README's ``bench`` block, from a
``glx.study.leaderboard.Board``. Nothing in them is typed by hand."""

from __future__ import annotations

import os
import statistics
from collections.abc import Mapping
from pathlib import Path

from glx.methods.catalog import field_methods
from glx.study.blocks import write_block
from glx.study.leaderboard import (
    MEASURES,
    Board,
    against_field,
    leader_tests,
    separation,
)
from glx.study.stats import ALPHA
from glx.study.suite import BASELINE


def _fmt(value: float | None) -> str:
    return "–" if value is None else f"{value:.3g}"


def _median(values: Mapping[int, float]) -> float | None:
    return statistics.median(values.values()) if values else None


def _mean(values: Mapping[int, float]) -> float | None:
    return statistics.fmean(values.values()) if values else None


def task_table(board: Board, task: str) -> list[str]:
    """One task's rows: every entry's seeds, areas, scores, NLPD, seconds and ranks."""
    rows = ["| entry | seeds | one-step area | long-term area | score (rank) | reachable "
            "one-step | reachable long-term | reachable score (rank) | NLPD | reachable NLPD "
            "| s per run |", "|---|---|---|---|---|---|---|---|---|---|---|"]

    def ranked(entry: str, score: str) -> str:
        place = board.task_ranks[score].get(task, {}).get(entry)
        return _fmt(board.mean_score(task, entry, score)) + (f" ({place:g})" if place else "")

    for entry in sorted(board.results[task], key=lambda e: board.task_ranks["score"].get(task, {})
                        .get(e, float("inf"))):
        res = board.results[task][entry]
        rows.append(f"| {entry} | {len(res.seeds)} | {_fmt(_mean(res.area('one-step')))} | "
                    f"{_fmt(_mean(res.area('long-term')))} | {ranked(entry, 'score')} | "
                    f"{_fmt(_mean(res.area('reachable one-step')))} | "
                    f"{_fmt(_mean(res.area('reachable long-term')))} | "
                    f"{ranked(entry, 'reachable')} | "
                    f"{_fmt(_median(res.nlpd.get('nlpd', {})))} | "
                    f"{_fmt(_median(res.nlpd.get('reachable nlpd', {})))} | "
                    f"{_fmt(_median(res.seconds))} |")
    return rows


def below_prior(board: Board, task: str, score: str = "score") -> tuple[int, int] | None:
    """How many of ``task``'s entries (random actions left out) have a mean ``score``
    below the better prior mean's, and of how many; ``None`` without that prior level."""
    values = [v[score] for v in board.prior.get(task, {}).values() if score in v]
    if not values:
        return None
    means = [m for e in board.results[task]
             if e != BASELINE and (m := board.mean_score(task, e, score)) is not None]
    return sum(m < min(values) for m in means), len(means)


def prior_line(board: Board, task: str) -> str:
    """The sentence giving what a model that has learnt nothing scores on ``task`` and
    how many entries score below it; '' without the task's prior levels."""
    parts = []
    for score, label in (("score", "score"), ("reachable", "reachable score")):
        if (count := below_prior(board, task, score)) is None:
            continue
        values = {p: v[score] for p, v in board.prior[task].items() if score in v}
        parts.append(f"{label} {' and '.join(f'{_fmt(v)} ({p})' for p, v in values.items())}"
                     f", {count[0]} of {count[1]} entries below the better")
    if not parts:
        return ""
    return ("A model that has learnt nothing (the GP's prior mean as its prediction: "
            "x′ = 0, or x′ = x as with delta targets): " + "; ".join(parts) + ".")


def blind_tasks(board: Board, share: float = 0.2) -> str:
    """The sentence naming, per score, the ranked tasks where at most ``share`` of the
    entries score below a model that has learnt nothing (there the ranks order how far
    each model falls short of its prior); '' where there are none."""
    parts = []
    for score, label in (("score", "the box's score"), ("reachable", "the reachable score")):
        blind = [f"{t} ({c[0]} of {c[1]})" for t in board.ranked[score]
                 if (c := below_prior(board, t, score)) and c[0] <= share * c[1]]
        if blind:
            parts.append(f"by {label} on {', '.join(blind)}")
    if not parts:
        return ""
    return (f"At most {share:.0%} of the entries beat a model that has learnt nothing (the "
            "better of the GP's two prior means as the prediction) " + "; ".join(parts)
            + ": there the ranks order how far each model falls short of it.")


def duration(seconds: float, about: str = "about") -> str:
    """``seconds`` in words, roughly: 'under a minute', 'about 44 min', 'about 2.3 h'
    (``about``: the word before the amount, e.g. 'at least')."""
    if seconds < 60:
        return "under a minute" if about == "about" else f"{about} a few seconds"
    amount = f"{seconds / 60:.0f} min" if seconds < 5400 else f"{seconds / 3600:.1f} h"
    return f"{about} {amount}"


def still_to_run(board: Board, task: str) -> str:
    """The sentence naming a task's entries short of its seeds, with the seeds they have,
    the time left by their finished runs (the median in-loop seconds of an entry's runs
    here × its seeds to go, one run at a time; none for an entry without a finished run,
    so that the total is then a lower bound) and the command that continues them; ''
    where every entry has them all."""
    seeds = len(board.suite.task(task).seeds)
    short, total, unknown = [], 0.0, 0
    for e in board.suite.entries:
        res = board.results[task].get(e.name)
        have = len(res.seeds) if res else 0
        if have >= seeds:
            continue
        if res and res.seconds:
            left = statistics.median(res.seconds.values()) * (seeds - have)
            total += left
            short.append(f"{e.name} ({have} of {seeds}, {duration(left)})")
        else:
            short.append(f"{e.name} ({have} of {seeds})")
            unknown += 1
    if not short:
        return ""
    suite = "" if board.suite.name == "default" else f" --suite {board.suite.name}"
    time = ""
    if total:
        time = (f"; {duration(total, 'at least' if unknown else 'about')} of in-loop time "
                "one run at a time, by the median of each entry's finished runs here")
        time += f", {unknown} without one not counted" if unknown else ""
    return (f"Still to run: {', '.join(short)} (`python -m glx.study bench{suite} --tasks "
            f"{task}` continues them){time}.")


def rank_table(board: Board) -> list[str]:
    """Every entry's rank per ranked task and its mean rank, best first; reachable beside."""
    tasks = board.ranked["score"]
    rows = ["| entry | mean rank | mean rank, reachable | " + " | ".join(tasks) + " |",
            "|---|---|---|" + "---|" * len(tasks)]
    for entry in board.order():
        cells = [f"{board.task_ranks['score'][t][entry]:g}" for t in tasks]
        reach = board.rank["reachable"].get(entry)
        rows.append(f"| {entry} | {board.rank['score'][entry]:.2f} | {_fmt(reach)} | "
                    + " | ".join(cells) + " |")
    return rows


def test_table(board: Board) -> list[str]:
    tests = leader_tests(board)
    if not tests:
        return []
    leader = board.order()[0]
    tied = [e for e in board.order()[1:] if board.rank["score"][e] == board.rank["score"][leader]]
    rows = [f"The leader, **{leader}**"
            + (f" (tied in mean rank with {', '.join(tied)}; first in the suite's order)"
               if tied else "") + ", against each entry (one-sided paired Wilcoxon on the "
            f"per-seed score; Holm over all {len(tests)} tests; *better by*: the median over "
            "seeds of the other's score minus the leader's; the leader is picked by the "
            "same scores, so a small p says its margin is large for the seeds' spread, not "
            "that a fresh set of seeds would confirm it):", "",
            "| task | against | seeds | leader better on | better by | p | Holm's p |",
            "|---|---|---|---|---|---|---|"]
    rows += [f"| {t} | {o} | {n} | {w} | {b:+.3g} | {p:.2g} | {a:.2g} |"
             for t, o, n, w, b, p, a in tests]
    shown = sum(a < ALPHA for *_, a in tests)
    return [*rows, "", f"The leader is significantly better (Holm's p < {ALPHA}) in {shown} "
            f"of {len(tests)} comparisons."]


def field_lines(board: Board) -> list[str]:
    """Whether a method of glx's beats every one of the field's baselines on most tasks."""
    res = against_field(board)
    if not res:
        return []
    n = len(board.ranked["score"])
    lines = [f"Does one of glx's methods beat every one of the field's baselines "
             f"({', '.join(f for f in field_methods() if f in board.rank['score'])}) on a "
             f"majority of the {n} tasks? Per entry: tasks where its mean score is below each "
             f"baseline's; tasks where it is better than each at one-sided paired p < {ALPHA} "
             "(uncorrected):", ""]
    lines += [f"* {e}: lower on {lo}, significantly better on {sig} of {k}"
              for e, (lo, sig, k) in res.items()]
    winners = [e for e, (_, sig, k) in res.items() if sig > k / 2]
    lower = [e for e, (lo, _, k) in res.items() if lo > k / 2]
    lines += ["", "**" + (f"Yes: {', '.join(winners)}." if winners else
                          "No method of glx's does, at p < 0.05." +
                          (f" Lower mean scores than every baseline on a majority: "
                           f"{', '.join(lower)}." if lower else "")) + "**"]
    return lines


def _band(values: list[float]) -> tuple[float, float, float]:
    if len(values) == 1:
        return values[0], values[0], values[0]
    q1, q2, q3 = statistics.quantiles(values, n=4, method="inclusive")
    return q2, q1, q3


def curves_figure(board: Board, task: str, out: Path) -> Path:
    """A task's curves: median and quartiles over seeds of each measure, every entry; the
    better prior mean's level (a model that has learnt nothing) as a black dash-dotted
    line, unless it lies above every curve's range."""
    from glx.report.figures import log_y, pyplot_style

    plt, rc = pyplot_style()
    measures = [m for m in MEASURES if any(m in r.curves for r in board.results[task].values())]
    with plt.rc_context(rc):
        fig, axes = plt.subplots(1, len(measures), figsize=(2.4 * len(measures), 2.2),
                                 squeeze=False)
        cmap = plt.get_cmap("tab20")
        for ax, measure in zip(axes[0], measures, strict=True):
            ranked = board.order()
            for i, entry in enumerate([*ranked, *(e for e in board.results[task]
                                                  if e not in ranked)]):
                res = board.results[task].get(entry)
                if res is None or measure not in res.curves:
                    continue
                per_it = list(zip(*res.curves[measure].values(), strict=True))
                mid, lo, hi = zip(*(_band(list(v)) for v in per_it), strict=True)
                style = "--" if "+" in entry else "-"
                ax.plot(res.samples, mid, style, lw=1.1, color=cmap(i % 20), label=entry)
                ax.fill_between(res.samples, lo, hi, color=cmap(i % 20), alpha=0.08, lw=0)
            ax.axhline(1.0, color="0.5", lw=0.6, ls=":")
            log_y(ax)  # ratios from several times random's final to a tenth
            floor = [v[measure] for v in board.prior.get(task, {}).values() if measure in v]
            if floor:  # shown below the curves (where it tells most), left off far above
                low, high = ax.get_ylim()
                ax.axhline(min(floor), color="k", lw=0.9, ls="-.", label="learnt nothing")
                ax.set_ylim(min(low, 0.9 * min(floor)), high)
            ax.set_title(measure)
            ax.set_xlabel("samples")
            ax.grid(alpha=0.25, lw=0.5)
        axes[0][0].set_ylabel("error ÷ random's final")
        handles, labels = axes[0][0].get_legend_handles_labels()
        fig.legend(handles, labels, loc="upper center", bbox_to_anchor=(0.5, -0.04),
                   ncol=min(len(labels), 8), frameon=False)
        path = out / f"{task}.png"
        fig.savefig(path, dpi=150, bbox_inches="tight")
        plt.close(fig)
    return path


def ranks_figure(board: Board, out: Path) -> Path:
    """Every entry's rank on every task (a heat map), best mean rank at the top."""
    from glx.report.figures import pyplot_style

    plt, rc = pyplot_style()
    order, tasks = board.order(), board.ranked["score"]
    grid = [[board.task_ranks["score"][t][e] for t in tasks] for e in order]
    with plt.rc_context(rc):
        fig, ax = plt.subplots(figsize=(1.0 + 0.55 * len(tasks), 0.8 + 0.28 * len(order)))
        im = ax.imshow(grid, cmap="viridis_r", aspect="auto")
        ax.set_xticks(range(len(tasks)), tasks, rotation=40, ha="right")
        ax.set_yticks(range(len(order)),
                      [f"{e} ({board.rank['score'][e]:.1f})" for e in order])
        for i, row in enumerate(grid):
            for j, value in enumerate(row):
                ax.text(j, i, f"{value:g}", ha="center", va="center", fontsize=6,
                        color="white" if value > len(order) / 2 else "black")
        ax.set_title("rank per task (mean rank)")
        fig.colorbar(im, ax=ax, fraction=0.04, pad=0.02)
        path = out / "ranks.png"
        fig.savefig(path, dpi=150, bbox_inches="tight")
        plt.close(fig)
    return path


def board_lines(board: Board, figures: Path | None, link: str = "") -> list[str]:
    """The ``leaderboard`` block: mean ranks, the tests, the field question, every task."""
    if not board.tasks or not board.rank["score"]:
        return ["No task has complete runs of random yet (`python -m glx.study bench`)."]
    seeds = {t.name: len(t.seeds) for t in board.suite.tasks}
    ranked = board.ranked["score"]
    rest = [t for t in board.tasks if t not in ranked]
    entries = [e.name for e in board.suite.entries]
    unranked = [e for e in entries if e not in board.rank["score"]]
    lines = [f"Suite `{board.suite.name}`: {len(board.tasks)} of {len(board.suite.tasks)} "
             f"tasks with runs; {len(board.rank['score'])} of {len(entries)} entries ranked "
             f"on {len(ranked)} tasks, the largest block of tasks × entries with all of "
             "their seeds' runs that keeps every entry finished on most tasks"
             + (f" (not ranked yet: {', '.join(unranked)})" if unranked else "")
             + (f"; {', '.join(rest)} in their tables below only" if rest else "") + ".",
             "", "### Mean ranks", "", *rank_table(board), "",
             f"The reachable mean ranks are over their own block: "
             f"{len(board.rank['reachable'])} entries on "
             f"{', '.join(board.ranked['reachable']) or 'no task'}.", ""]
    if blind := blind_tasks(board):
        lines += [blind, ""]
    if figures is not None:
        lines += [f"![ranks per task]({link}{figures.name}/ranks.png)", ""]
    lines += ["### The leader against the others", "", *test_table(board), "",
              "### Against the field's baselines", "", *field_lines(board), "",
              "### Per task", "",
              "Areas: the mean over iterations of error ÷ random's final (1 = random "
              "actions' final error throughout); score = the mean of the one-step and "
              "long-term areas, reachable score the same on visited states; NLPD: final "
              "one-step, mean over dimensions (nats), median over seeds (one seed whose "
              "model is sure where it is wrong can reach 1e21 and would swamp a mean); "
              "s per run: median in-loop seconds. "
              "In the curves, the black dash-dotted line is the better prior mean's level "
              "(a model that has learnt nothing), left off where it lies above them all.",
              ""]
    for task in board.tasks:
        spec = board.suite.task(task)
        box, visited = separation(board, task), separation(board, task, "reachable")
        lines += [f"#### {task}", "", f"{spec.why} (`{' '.join(spec.overrides)}`, up to "
                  f"{seeds[task]} seeds)", "", *task_table(board, task), "",
                  f"Pairs of entries told apart (two-sided paired Wilcoxon p < {ALPHA}; "
                  f"after Holm over the pairs): by the score {box[0]} of {box[2]} ({box[1]}), "
                  f"by the reachable score {visited[0]} of {visited[2]} ({visited[1]})."
                  + holm_floor(seeds[task], max(box[2], visited[2])), ""]
        if line := prior_line(board, task):
            lines += [line, ""]
        if todo := still_to_run(board, task):
            lines += [todo, ""]
        if figures is not None:
            lines += [f"![curves, {task}]({link}{figures.name}/{task}.png)", ""]
    return lines


def holm_floor(seeds: int, pairs: int) -> str:
    """The sentence saying when Holm's correction cannot reject at all: with n seeds the
    exact two-sided signed-rank p is at least 2 / 2^n (every seed on one side), so Holm's
    smallest adjusted p over m pairs is m · 2 / 2^n; '' where it can fall below ALPHA."""
    floor = pairs * 2 / 2 ** seeds
    if pairs == 0 or floor < ALPHA:
        return ""
    return (f" At {seeds} seeds no pair can pass Holm over {pairs} pairs: the smallest "
            f"two-sided p is 2/2^{seeds}, so the smallest corrected one is {floor:.2g}.")


def headline(board: Board, top: int = 5, figure: str | None = None) -> list[str]:
    """The README's lines: the top of the mean ranks, then the ranks ``figure`` (a link)."""
    order = board.order()
    if not order:
        return []
    n, m = len(board.ranked["score"]), len(board.ranked["reachable"])
    lines = [f"| place | method | mean rank over {n} of {len(board.suite.tasks)} tasks | "
             f"on reachable states, over {m} task{'' if m == 1 else 's'} |",
             "|---|---|---|---|",
             *(f"| {i + 1} | {e} | {board.rank['score'][e]:.2f} | "
               f"{_fmt(board.rank['reachable'].get(e))} |" for i, e in enumerate(order[:top]))]
    if blind := blind_tasks(board):
        lines += ["", blind]
    return lines + ([] if figure is None else ["", f"![ranks per task]({figure})"])


def write_leaderboard(board: Board, doc: Path, figures: Path | None,
                      readme: Path | None = None) -> list[str]:
    """Write the ``leaderboard`` block of ``doc`` (figures into ``figures``, linked from
    ``doc``) and the ``bench`` block of ``readme``; return the block's lines."""
    if figures is not None and board.tasks and board.rank["score"]:
        figures.mkdir(parents=True, exist_ok=True)
        for task in board.tasks:
            curves_figure(board, task, figures)
        ranks_figure(board, figures)
    link = ""
    if figures is not None:
        rel = os.path.relpath(figures.parent, doc.parent)
        link = "" if rel == "." else rel + "/"
    lines = board_lines(board, figures, link)
    write_block(doc, "leaderboard", ["", *lines, ""])
    if readme is not None:
        ranks = figures / "ranks.png" if figures is not None else None
        figure = (os.path.relpath(ranks, readme.parent)
                  if ranks is not None and ranks.is_file() else None)
        write_block(readme, "bench", ["", *headline(board, figure=figure), ""])
    return lines
