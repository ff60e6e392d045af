"""The study's measure and its tests: error ÷ random, paired Wilcoxon tests, Holm.

**Error ÷ random** (``error_ratios``): a run's final RMSE per GP-state dimension divided by
random actions' mean final RMSE on that dimension, averaged over the dimensions (1 = no
better than random actions; lower is better), for one-step (eq. 20) and long-term (eq. 23)
prediction. The dimensions are put on one scale this way because their units differ. It
is the study's measure, and not the record's ``onestep_score`` / ``longterm_score``, which
divide by the spread of the evaluation's true values and need no random runs. Runs with
another model setting (an ablation) are divided by the default model's random runs, so
that every table of a system is on one scale.

**Paired tests** (``paired``): a one-sided Wilcoxon signed-rank test over the seeds both
sides have (the runs of one seed share their initial data). "Better by" is the median over
seeds of how much the claimed better side is better, positive where the claim holds, for
every measure: the other's error ÷ random minus its own, or its own exploration ratio
minus the other's. Many tests at one level find some by chance: ``holm`` adjusts a family
of p-values (Holm 1979), as the before/after comparisons do.

**Pooled calibration** (``pool_calibration``): the runs' calibration records (the RMS of
the one-step standardised errors per distance bin) merged over seeds, as one record of
all their points.
"""

from __future__ import annotations

import math
import statistics
from collections.abc import Iterable, Mapping, Sequence
from typing import NamedTuple

from scipy.stats import wilcoxon

from glx.report.tables import mean_std_cell

#: the test level of every "yes" in the study's tables
ALPHA = 0.05
#: the per-dimension accuracy families an error ÷ random is made from
FAMILIES = ("onestep_rmse", "longterm_rmse")
#: the table columns of a run's error ÷ random (one-step, long-term)
ERROR_COLUMNS = "one-step error ÷ random | long-term error ÷ random"

#: ``{seed: {dimension: final RMSE}}``
Finals = dict[int, dict[str, float]]


def random_baseline(random: Finals) -> dict[str, float]:
    """Random actions' mean final RMSE per dimension: the denominators of error ÷ random."""
    dims = list(next(iter(random.values())))
    return {d: statistics.fmean(v[d] for v in random.values()) for d in dims}


def error_ratio(rmse: Mapping[str, float], base: Mapping[str, float]) -> float:
    """One run's error ÷ random: the mean over dimensions of its RMSE ÷ ``base``'s."""
    return statistics.fmean(rmse[d] / base[d] for d in base)


def error_ratios(finals: Finals, base: Mapping[str, float]) -> dict[int, float]:
    """``{seed: error ÷ random}`` of one method's runs (the module docstring)."""
    return {s: error_ratio(v, base) for s, v in finals.items()}


class Paired(NamedTuple):
    """A paired one-sided test of "``better`` is better than ``worse``"."""

    seeds: int  # seeds both sides have
    wins: int  # seeds where the claimed better side is better
    better_by: float  # median over seeds, positive where the claim holds
    p: float  # one-sided p of the claim
    p_opposite: float  # one-sided p of the opposite claim


def paired(better: Mapping[int, float], worse: Mapping[int, float],
           lower_is_better: bool = True) -> Paired:
    """The paired test of "``better`` is better than ``worse``" over the seeds both have.

    Wilcoxon's signed-rank test (scipy: exact below 50 seeds without ties or zeros) on
    the per-seed gains, one-sided both ways; no seed both sides have, or every gain
    zero, gives p = 1 both ways.
    """
    seeds = sorted(set(better) & set(worse))
    gain = [(worse[s] - better[s]) if lower_is_better else (better[s] - worse[s])
            for s in seeds]
    wins = sum(g > 0 for g in gain)
    if not any(gain):
        return Paired(len(seeds), wins, 0.0, 1.0, 1.0)
    return Paired(len(seeds), wins, statistics.median(gain),
                  float(wilcoxon(gain, alternative="greater").pvalue),
                  float(wilcoxon(gain, alternative="less").pvalue))


def two_sided(first: Sequence[float], second: Sequence[float]) -> float:
    """Two-sided Wilcoxon signed-rank p of the paired differences ``second - first``
    (1 where every difference is zero)."""
    diff = [b - a for a, b in zip(first, second, strict=True)]
    return float(wilcoxon(diff).pvalue) if any(diff) else 1.0


def verdict(test: Paired, alpha: float = ALPHA) -> str:
    """``yes`` (the claim at p < alpha), ``reversed`` (the opposite) or ``not shown``."""
    if test.p < alpha:
        return "yes"
    return "reversed" if test.p_opposite < alpha else "not shown"


def holm(pvalues: Sequence[float]) -> list[float]:
    """Holm's step-down adjusted p-values, in the order given.

    Sorted ascending, the ``k``-th smallest (from 0) of ``n`` becomes
    ``max_{j <= k} min(1, (n - j) p_(j))``; rejecting where the adjusted p is below
    ``alpha`` keeps the family-wise error rate at ``alpha``.
    """
    order = sorted(range(len(pvalues)), key=pvalues.__getitem__)
    adjusted, running = [0.0] * len(pvalues), 0.0
    for rank, i in enumerate(order):
        running = max(running, min(1.0, (len(pvalues) - rank) * pvalues[i]))
        adjusted[i] = running
    return adjusted


def cell(values: Mapping[int, float] | Iterable[float]) -> str:
    """``mean ± std`` over seeds, in the number format of glx's tables."""
    return mean_std_cell(list(values.values() if isinstance(values, Mapping) else values))


def pool_calibration(parts: Sequence[dict[str, list]]) -> dict[str, list]:
    """Several ``calibration`` records with the same edges as one: each bin's RMS of z
    over all their points (each part's mean square weighed by its points), as if
    ``glx.evaluation.metrics.calibration`` had been given all their errors and distances
    at once.

    Raises:
        ValueError: the parts' bins differ, or there are none.
    """
    if not parts:
        raise ValueError("pool_calibration: no calibration records to pool")
    edges = parts[0]["edges"]
    if any(part["edges"] != edges for part in parts):
        raise ValueError(f"pool_calibration: the records' bins differ (first {edges})")
    n = [sum(part["n"][b] for part in parts) for b in range(len(edges))]
    squares = [sum(part["n"][b] * part["rms_z"][b] ** 2 for part in parts if part["n"][b])
               for b in range(len(edges))]
    return {"edges": list(edges), "n": n,
            "rms_z": [math.sqrt(sq / k) if k else None for sq, k in zip(squares, n, strict=True)]}
