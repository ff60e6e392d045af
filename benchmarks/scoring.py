"""The study's scores and paired tests: one home for the benchmarks that compare methods
(results_readme.py, beyond.py, method_design.py).

A run's error ÷ random (its "score" in these benchmarks' code): the mean over GP-state
dimensions of its final RMSE divided by the mean final RMSE of random actions on that
dimension (1 = as good as random actions; lower is better), for one-step (eq. 20) and
long-term (eq. 23) prediction. Not the record's ``onestep_score``/``longterm_score``,
which divide by the spread of the evaluation's true values and need no random runs. The
dimensions are put on one scale this way because their units differ. Runs with
another model setting (an ablation) are divided by the default model's random runs,
so that every table is on one scale.

Paired tests: a one-sided Wilcoxon signed-rank test over the seeds both sides have
(the runs of one seed share their initial data). "Better by" is the median over seeds
of how much the claimed better side is better, positive where the claim holds, for
every measure: the other's score minus its own, or its own exploration ratio minus
the other's.
"""

from __future__ import annotations

import statistics
from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import NamedTuple

from scipy.stats import wilcoxon

from glx.methods.catalog import new_methods, paper_methods
from glx.outputs import Record, RunDir
from glx.report import Group
from glx.report.tables import mean_std_cell

#: the table columns of a run's error ÷ random (one-step, long-term)
ERROR_COLUMNS = "one-step error ÷ random | long-term error ÷ random"
#: the study's systems and their names in tables
SYSTEMS = {"cartpole": "cart-pole", "reacher2": "modified Reacher-v2",
           "reacher3": "3-link reacher"}
#: the paper's four methods (its Table 2), beside the random baseline; and the new ones
PAPER, NEW = tuple(paper_methods()), tuple(new_methods())
#: the ablations of the study: the runs dir's suffix and the model setting
ABLATIONS = {"delta": "model.target=delta", "drop": "model.drop_invariant=true"}
#: the test level of every "yes" in the study's tables
ALPHA = 0.05
#: the families of per-dimension accuracy a score is made from
FAMILIES = ("onestep_rmse", "longterm_rmse")

Finals = dict[int, dict[str, float]]  # {seed: {dimension: final RMSE}}


def complete_runs(runs: Path, method: str) -> dict[int, list[Record]]:
    """``{seed: records}`` of the complete ``<method>_seed<k>`` run dirs under ``runs``."""
    out = {}
    for d in sorted(runs.glob(f"{method}_seed*")):
        run = RunDir(d)
        if run.is_complete():
            out[int(d.name.rsplit("seed", 1)[1])] = run.records()
    return out


def group_finals(group: Group, family: str) -> Finals:
    """``{seed: the final record's family}`` of a report group's runs."""
    return {r.seed: getattr(r.records[-1], family) for r in group.runs}


def baseline(random: Finals) -> dict[str, float]:
    """Random actions' mean final RMSE per dimension: the denominators of a score."""
    dims = list(next(iter(random.values())))
    return {d: statistics.fmean(v[d] for v in random.values()) for d in dims}


def scores(finals: Finals, base: Mapping[str, float]) -> dict[int, float]:
    """``{seed: score}`` of one method's runs (see the module docstring)."""
    return {s: statistics.fmean(v[d] / base[d] for d in base) for s, v in finals.items()}


def group_scores(groups: Mapping[str, Group], family: str,
                 base: Mapping[str, float] | None = None) -> dict[str, dict[int, float]]:
    """``{method: {seed: score}}``; against ``groups["random"]`` unless ``base`` is given."""
    base = base if base is not None else baseline(group_finals(groups["random"], family))
    return {m: scores(group_finals(g, family), base) for m, g in groups.items()}


class Paired(NamedTuple):
    seeds: int  # seeds both sides have
    wins: int  # seeds where the claimed better side is better
    better_by: float  # median over seeds, positive where the claim holds
    p: float  # one-sided p of the claim
    p_opposite: float  # one-sided p of the opposite claim


def paired(better: Mapping[int, float], worse: Mapping[int, float],
           lower_is_better: bool = True) -> Paired:
    """The paired test of "``better`` is better than ``worse``" (module docstring)."""
    seeds = sorted(set(better) & set(worse))
    gain = [(worse[s] - better[s]) if lower_is_better else (better[s] - worse[s])
            for s in seeds]
    wins = sum(g > 0 for g in gain)
    if not any(gain):
        return Paired(len(seeds), wins, 0.0, 1.0, 1.0)
    return Paired(len(seeds), wins, statistics.median(gain),
                  float(wilcoxon(gain, alternative="greater").pvalue),
                  float(wilcoxon(gain, alternative="less").pvalue))


def verdict(test: Paired) -> str:
    """``yes`` (the claim at p < ALPHA), ``reversed`` (the opposite) or ``not shown``."""
    if test.p < ALPHA:
        return "yes"
    return "reversed" if test.p_opposite < ALPHA else "not shown"


def cell(values: Mapping[int, float] | Iterable[float]) -> str:
    """``mean ± std`` over seeds, in the number format of glx's tables."""
    return mean_std_cell(list(values.values() if isinstance(values, Mapping) else values))

