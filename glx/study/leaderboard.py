"""The benchmark's leaderboard: accuracy against samples, per task, ranked across tasks.

For every task of a suite (``glx.study.suite``) and every entry (a method, or a method
with a setting), from the entry's complete run dirs:

* **Curves.** At every iteration ``i >= 1`` a run's error ÷ random: the mean over the
  GP-state dimensions of its RMSE at ``i`` divided by random actions' mean *final* RMSE
  on that dimension (one fixed denominator per task and measure, so a curve falls as the
  model learns and 1 is where random actions end). Four measures: one-step and long-term
  prediction on the paper's evaluation box (eqs. 20, 23), and the same on states the
  system really visits (``glx.evaluation.reachable``).
* **Areas.** The mean of a curve over the iterations (each iteration adds the same number
  of samples, so this is the area under the curve per sample): low where a method learns
  early as well as well. A run's **score** on a task is the mean of its one-step and
  long-term areas; its **reachable score** the same on the visited states.
* **Ranks.** Per task the entries ordered by their mean score over seeds (ties share the
  mean of their places); the **mean rank** over the tasks orders the leaderboard.
* **Tests.** The leader (the lowest mean rank) against every other entry on every task:
  one-sided paired Wilcoxon signed-rank over the seeds both have (a seed's runs share
  their initial data), Holm's correction over the whole table.
* **A model that has learnt nothing.** Per task, the error ÷ random of the GP's prior
  mean as the prediction (``glx.evaluation.prior``: ``x' = 0``, and ``x' = x`` as with
  delta targets), a constant curve, so its areas are its errors: an entry not below the
  better of them has learnt nothing that score can see. Computed from the task's
  evaluation settings once and kept in ``<results>/<task>/prior_mean.json``.
* **Beside them.** The final one-step negative log predictive density (mean over
  dimensions; lower is better; it rewards a calibrated variance as well as an accurate
  mean) on both sets, and the median in-loop seconds of a run; per task, how many pairs
  of entries each score tells apart (``separation``): the question whether the visited
  states separate methods where the paper's box does not.

``glx.study.bench`` writes them into ``docs/benchmark.md``, its figures and the README.
"""

from __future__ import annotations

import json
import os
import statistics
import subprocess
import sys
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path

from omegaconf import OmegaConf

from glx.config import evaluation_settings
from glx.methods.catalog import field_methods
from glx.outputs import CONFIG, Record
from glx.study.runs import complete_runs
from glx.study.stats import ALPHA, error_ratio, holm, paired, random_baseline
from glx.study.suite import BASELINE, Entry, Suite, Task

#: the measures of a curve: name -> the record's per-dimension RMSE family
MEASURES = {"one-step": "onestep_rmse", "long-term": "longterm_rmse",
            "reachable one-step": "reachable_onestep_rmse",
            "reachable long-term": "reachable_longterm_rmse"}
#: a score: the measures it averages
SCORES = {"score": ("one-step", "long-term"),
          "reachable": ("reachable one-step", "reachable long-term")}
NLPD = {"nlpd": "onestep_nlpd", "reachable nlpd": "reachable_onestep_nlpd"}
#: a task's prior means' RMSEs, beside its runs (``task_prior_rmse``)
PRIOR_FILE = "prior_mean.json"


@dataclass
class Result:
    """One entry on one task: per seed, its curves, areas, scores, NLPD and seconds."""

    samples: list[int] = field(default_factory=list)
    curves: dict[str, dict[int, list[float]]] = field(default_factory=dict)
    seconds: dict[int, float] = field(default_factory=dict)
    nlpd: dict[str, dict[int, float]] = field(default_factory=dict)

    @property
    def seeds(self) -> list[int]:
        return sorted(self.seconds)

    def area(self, measure: str) -> dict[int, float]:
        """``{seed: the mean of its curve over the iterations}``."""
        return {s: statistics.fmean(c) for s, c in self.curves.get(measure, {}).items()}

    def score(self, name: str = "score") -> dict[int, float]:
        """``{seed: the mean of the areas of SCORES[name]}``; the seeds with all of them."""
        areas = [self.area(m) for m in SCORES[name]]
        seeds = set.intersection(*(set(a) for a in areas))
        return {s: statistics.fmean(a[s] for a in areas) for s in sorted(seeds)}


def random_base(rnd: Mapping[int, Sequence]) -> dict[str, dict[str, float]]:
    """``{measure: random actions' mean final RMSE per dimension}``: the denominators, for
    the measures every random run records."""
    base = {}
    for measure, family in MEASURES.items():
        finals = {seed: getattr(r[-1], family) for seed, r in rnd.items()}
        if all(finals.values()):
            base[measure] = random_baseline(finals)
    return base


def task_runs(results: Path, task: Task, entries: Sequence[Entry]
              ) -> dict[str, dict[int, list[Record]]]:
    """``{entry name: {seed: records}}``: each entry's complete runs on ``task`` (read once
    per board: ``task_results`` and ``task_prior`` both work from them)."""
    return {e.name: complete_runs(e.runs(results, task), e.method, task.seeds)
            for e in entries}


def task_results(runs: Mapping[str, Mapping[int, Sequence]]) -> dict[str, Result]:
    """``{entry name: Result}`` of one task's runs (``task_runs``), for the entries that
    have complete runs; ``{}`` without complete random runs (the denominators)."""
    rnd = runs.get(BASELINE) or {}
    if not rnd:
        return {}
    base = random_base(rnd)
    out = {}
    for name, by_seed in runs.items():
        if not by_seed:
            continue
        res = Result()
        for seed, records in by_seed.items():
            scored = [r for r in records if r.iteration >= 1]
            res.samples = [r.n_samples for r in scored]
            res.seconds[seed] = sum(r.in_loop_seconds for r in records)
            for measure, b in base.items():
                if all(getattr(r, MEASURES[measure]) for r in scored):
                    res.curves.setdefault(measure, {})[seed] = [
                        error_ratio(getattr(r, MEASURES[measure]), b) for r in scored]
            for key, family in NLPD.items():
                final = getattr(scored[-1], family)
                if final:
                    res.nlpd.setdefault(key, {})[seed] = statistics.fmean(final.values())
        out[name] = res
    # areas compare only over the same samples: every curve cut to the shortest run's
    lengths = [len(c) for r in out.values() for cs in r.curves.values() for c in cs.values()]
    cut = min(lengths, default=0)
    if cut < max(lengths, default=0):
        for r in out.values():
            for cs in r.curves.values():
                for seed in cs:
                    cs[seed] = cs[seed][:cut]
            r.samples = r.samples[:cut]
    return out


def _kept_settings(path: Path) -> dict | None:
    """The settings a prior file was computed for; ``None`` where there is none to read."""
    try:
        return json.loads(path.read_text()).get("settings")
    except (FileNotFoundError, json.JSONDecodeError):
        return None


def task_prior_rmse(results: Path, task: Task, seed: int) -> dict[str, dict[str, dict[str, float]]]:
    """``{prior: {record family: {dimension: RMSE}}}`` of the GP's two prior means on
    ``task`` under the evaluation settings of its random run ``seed``: read from
    ``<results>/<task>/prior_mean.json`` where that holds them for the same settings,
    else written there first by ``python -m glx.evaluation.prior`` (which builds the
    task's system: the study itself only reads run dirs)."""
    config = Entry.parse(BASELINE).run_dir(results, task, seed) / CONFIG
    settings = evaluation_settings(OmegaConf.load(config))
    path = results / task.name / PRIOR_FILE
    if _kept_settings(path) != settings:
        env = {**os.environ, "MUJOCO_GL": "disable"}
        subprocess.run([sys.executable, "-m", "glx.evaluation.prior", str(config), str(path)],
                       env=env, check=True)
    return json.loads(path.read_text())["rmse"]


def task_prior(results: Path, task: Task, rnd: Mapping[int, Sequence]
               ) -> dict[str, dict[str, float]]:
    """``{prior: {measure or score: error ÷ random}}`` of the two prior means on ``task``
    (constant curves: each area is the error itself), from its complete random runs
    ``rnd`` (``{seed: records}``, the denominators); ``{}`` without them."""
    if not rnd:
        return {}
    base = random_base(rnd)
    out = {}
    for prior, rmse in task_prior_rmse(results, task, next(iter(rnd))).items():
        levels = {m: error_ratio(rmse[MEASURES[m]], b) for m, b in base.items()
                  if MEASURES[m] in rmse}
        levels.update({name: statistics.fmean(levels[m] for m in parts)
                       for name, parts in SCORES.items() if all(m in levels for m in parts)})
        out[prior] = levels
    return out


def ranks(means: Mapping[str, float]) -> dict[str, float]:
    """Places 1, 2, ... by ascending value; tied values share the mean of their places."""
    order = sorted(means, key=means.__getitem__)
    out, i = {}, 0
    while i < len(order):
        j = i
        while j + 1 < len(order) and means[order[j + 1]] == means[order[i]]:
            j += 1
        for k in range(i, j + 1):
            out[order[k]] = (i + j) / 2 + 1
        i = j + 1
    return out


@dataclass
class Board:
    """A suite's leaderboard: every task's results, the ranks and the mean ranks."""

    suite: Suite
    results: dict[str, dict[str, Result]]  # task -> entry -> Result
    rank: dict[str, dict[str, float]]  # score name -> entry -> mean rank
    task_ranks: dict[str, dict[str, dict[str, float]]]  # score name -> task -> entry -> rank
    ranked: dict[str, list[str]]  # score name -> the tasks its mean ranks are over
    prior: dict[str, dict[str, dict[str, float]]] = field(default_factory=dict)
    # task -> prior mean -> measure or score -> error ÷ random (``task_prior``)

    @property
    def tasks(self) -> list[str]:
        return [t.name for t in self.suite.tasks if self.results.get(t.name)]

    def order(self, score: str = "score") -> list[str]:
        """The entries ranked on every task, best mean rank first."""
        return sorted(self.rank[score], key=self.rank[score].__getitem__)

    def mean_score(self, task: str, entry: str, score: str = "score") -> float | None:
        res = self.results[task].get(entry)
        values = res.score(score) if res else {}
        return statistics.fmean(values.values()) if values else None


def ranked_block(means: Mapping[str, Mapping[str, float | None]], entries: Sequence[str]
                 ) -> tuple[list[str], list[str]]:
    """The tasks and entries to rank: the largest block of tasks x entries in which every
    entry has a score on every task (most cells; on a tie, more tasks, then the suite's
    order), so that a task still running neither empties the board nor keeps a finished
    one out -- among the blocks that hold every entry scored on a majority of the tasks.

    That condition keeps an entry that has finished most tasks (a field baseline slow on
    one of them) on the board at the cost of a task's place in the mean ranks, rather than
    a task at the cost of the entry; an entry that has finished only a few tasks (one just
    added) waits. Where no block holds them all (majorities of three or more entries need
    not share a task), the largest block of all.

    ``means``: task -> entry -> mean score or None. A best block's entries are those
    common to its tasks, so it is found among the intersections of the tasks' entry sets
    (closed under intersection: a handful for any real suite), each with every task that
    holds it."""
    scored = {t: frozenset(e for e in entries if m.get(e) is not None)
              for t, m in means.items()}
    sets = {v for v in scored.values() if v}
    while True:
        more = {a & b for a in sets for b in sets} - {frozenset()}
        if more <= sets:
            break
        sets |= more
    required = frozenset(e for e in entries
                         if 2 * sum(e in s for s in scored.values()) > len(scored))
    sets = {c for c in sets if required <= c} or sets
    order = {t: i for i, t in enumerate(means)}
    best: tuple = (0, 0, (), [], [])
    for common in sets:
        tasks = [t for t in means if common <= scored[t]]
        key = (len(tasks) * len(common), len(tasks), tuple(-order[t] for t in tasks))
        if key > best[:3]:
            best = (*key, tasks, [e for e in entries if e in common])
    return best[3], best[4]


def leaderboard(suite: Suite, results: Path) -> Board:
    """Read every task's runs and rank the entries (the module docstring).

    Per score, the ranks are those of ``ranked_block``: the largest block of tasks x
    entries scored on every one of the task's seeds (among those holding every entry
    scored so on a majority of the tasks), each task's ranks among the block's
    entries alone, so that every mean rank is over the same tasks, competitors and seeds
    (an entry still running is not placed on a mean of its first few seeds); the other
    entries and tasks appear in their tasks' tables without a place. Every task with
    runs gets its prior means' levels (``task_prior``).
    """
    per_task, prior = {}, {}
    for t in suite.tasks:
        runs = task_runs(results, t, suite.entries)
        per_task[t.name] = task_results(runs)
        if per_task[t.name]:
            prior[t.name] = task_prior(results, t, runs[BASELINE])
    board = Board(suite, per_task, {}, {}, {}, prior)
    names = [e.name for e in suite.entries]
    seeds = {t.name: len(t.seeds) for t in suite.tasks}

    def full(task: str, entry: str, score: str) -> float | None:
        res = per_task[task].get(entry)
        return (board.mean_score(task, entry, score)
                if res and len(res.score(score)) == seeds[task] else None)

    for score in SCORES:
        means = {t: {e: full(t, e, score) for e in names} for t in board.tasks}
        tasks, common = ranked_block(means, names)
        board.ranked[score] = tasks
        board.task_ranks[score] = {t: ranks({e: means[t][e] for e in common}) for t in tasks}
        board.rank[score] = {e: statistics.fmean(board.task_ranks[score][t][e] for t in tasks)
                             for e in common}
    return board


def leader_tests(board: Board, score: str = "score"
                 ) -> list[tuple[str, str, int, int, float, float, float]]:
    """The leader against every other entry on every task: ``(task, other, seeds, leader
    wins, better by, p, Holm's p)``."""
    order = board.order(score)
    if not order:
        return []
    leader, rows = order[0], []
    for task in board.ranked[score]:
        mine = board.results[task][leader].score(score)
        for other in order[1:]:
            test = paired(mine, board.results[task][other].score(score))
            rows.append((task, other, test.seeds, test.wins, test.better_by, test.p))
    adjusted = holm([r[-1] for r in rows])
    return [(*r, a) for r, a in zip(rows, adjusted, strict=True)]


def against_field(board: Board, score: str = "score") -> dict[str, tuple[int, int, int]]:
    """Per entry of glx's own (neither random nor one of the field's methods): on how many
    tasks its mean score is below every field method's, on how many it is better than every
    one at one-sided paired p < ALPHA, of how many tasks."""
    field_entries = [e.name for e in board.suite.entries if e.method in field_methods()
                     and e.setting is None and e.name in board.rank[score]]
    method = {e.name: e.method for e in board.suite.entries}
    out = {}
    for entry in board.order(score):
        if method[entry] in (BASELINE, *field_methods()) or not field_entries:
            continue  # random, the field's methods and their variants (greedy+closed)
        lower = significant = 0
        for task in board.ranked[score]:
            mine = board.results[task][entry].score(score)
            means = {f: board.mean_score(task, f, score) for f in field_entries}
            lower += all(statistics.fmean(mine.values()) < m for m in means.values())
            significant += all(paired(mine, board.results[task][f].score(score)).p < ALPHA
                               for f in field_entries)
        out[entry] = (lower, significant, len(board.ranked[score]))
    return out


def separation(board: Board, task: str, score: str = "score") -> tuple[int, int, int]:
    """How well a score tells a task's entries apart: of all pairs of entries, how many
    differ at two-sided paired Wilcoxon p < ALPHA, uncorrected and after Holm's correction
    over the pairs; and the number of pairs."""
    names = [e for e in board.results[task] if board.results[task][e].score(score)]
    ps = []
    for i, a in enumerate(names):
        for b in names[i + 1:]:
            test = paired(board.results[task][a].score(score),
                          board.results[task][b].score(score))
            ps.append(min(1.0, 2 * min(test.p, test.p_opposite)))
    return (sum(p < ALPHA for p in ps), sum(p < ALPHA for p in holm(ps)), len(ps))
