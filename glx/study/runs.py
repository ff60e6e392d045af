"""Where the study's runs live and how its tables read them.

A study's runs: ``<results>/<system>/runs[_<setting>]/<method>_seed<k>/``, run dirs of
``python -m glx`` (``glx.outputs``), read through ``glx.outputs.RunDir`` and
``glx.report.load_sweep``.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path

from glx.methods.catalog import new_methods, paper_methods
from glx.outputs import Record, RunDir
from glx.report import Group, load_sweep
from glx.study.stats import Finals, error_ratios, random_baseline

#: the study's systems and their names in tables
SYSTEMS = {"cartpole": "cart-pole", "reacher2": "modified Reacher-v2",
           "reacher3": "3-link reacher"}
#: the paper's four methods (its Table 2), beside the random baseline; and the new ones
PAPER, NEW = tuple(paper_methods()), tuple(new_methods())
#: the study's settings beyond the defaults, each run in its own runs dir (its suffix):
#: the model's ablations, and closed-loop execution (its re-plan interval chosen in
#: docs/decisions.md)
SETTINGS = {"delta": "model.target=delta", "drop": "model.drop_invariant=true",
            "closed": "execution.replan_every=10"}
#: the settings that change the model (the ablations of the study's docs)
ABLATIONS = ("delta", "drop")


def runs_dir(results: Path, system: str, setting: str | None = None) -> Path:
    """``<results>/<system>/runs[_<setting>]``: one study cell's run dirs."""
    return Path(results) / system / (f"runs_{setting}" if setting else "runs")


def run_name(method: str, seed: int) -> str:
    """``<method>_seed<k>``: a run dir's name inside a runs dir."""
    return f"{method}_seed{seed}"


def complete_runs(runs: Path, method: str, seeds: Sequence[int] | None = None
                  ) -> dict[int, list[Record]]:
    """``{seed: records}`` of the complete ``<method>_seed<k>`` run dirs under ``runs``,
    in the order of ``seeds`` (default: every seed there, by dir name)."""
    if seeds is None:
        seeds = [int(d.name.rsplit("seed", 1)[1])
                 for d in sorted(Path(runs).glob(f"{method}_seed*"))]
    out = {}
    for seed in seeds:
        records = RunDir(Path(runs) / run_name(method, seed)).complete_records()
        if records is not None:
            out[seed] = records
    return out


def groups_by_method(runs: Path, system: str) -> dict[str, Group]:
    """The report's groups of one runs dir, one per method (its label); ``{}`` where there
    is no such dir."""
    if not Path(runs).is_dir():
        return {}
    return {g.method: g for g in load_sweep(runs).groups.get(system, [])}


def group_finals(group: Group, family: str) -> Finals:
    """``{seed: the final record's family}`` of a report group's runs."""
    return {r.seed: getattr(r.records[-1], family) for r in group.runs}


def group_error_ratios(groups: Mapping[str, Group], family: str,
                       base: Mapping[str, float] | None = None) -> dict[str, dict[int, float]]:
    """``{method: {seed: error ÷ random}}``; against ``groups["random"]`` unless ``base``
    (random's mean final RMSE per dimension) is given."""
    base = base if base is not None else random_baseline(group_finals(groups["random"],
                                                                      family))
    return {m: error_ratios(group_finals(g, family), base) for m, g in groups.items()}


def exploration(groups: Mapping[str, Group]) -> dict[str, dict[int, float]]:
    """``{method: {seed: final exploration ratio}}`` (eq. 25)."""
    return {m: g.final("exploration_ratio") for m, g in groups.items()}
