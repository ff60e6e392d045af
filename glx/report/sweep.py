"""A sweep's jobs, read through ``glx.outputs``, and its complete runs grouped by setting.

Every directory under the sweep dir that holds a run's ``config.yaml`` (glx's own,
or Hydra's ``.hydra/config.yaml`` for a job that never started) is a job:
complete (its ``metrics.jsonl`` reaches ``n_iter``), incomplete (stopped, or still
running) or failed (the run recorded a failure in ``run.json``, or was refused
before it started). Complete runs are grouped by system (``system_name``), then by
every setting that differs between the runs (seed aside), each named in the
group's label; incomplete and failed jobs are listed, never averaged.
"""

from __future__ import annotations

import json
import statistics
from collections import defaultdict
from dataclasses import dataclass, field
from functools import cached_property
from pathlib import Path
from typing import Any

from glx.config import flatten_config, glx_defaults, group_file, group_options
from glx.outputs import CONFIG, HYDRA, Record, RunDescription, RunDir, reached_the_end

# settings that never split a group: the seed is what a group averages over; the
# rest change how a run is executed, not what it computes
NOT_SETTINGS = ("seed", "resume", "progress", "torch_threads")
# copies of other settings in a resolved config (``horizons.`` in runs of glx < 0.2; the
# method's ``rollout_length`` is the run's, passed to it by its YAML)
COPIES = ("horizons.", "method.planner.", "method.rollout_length")
# settings a system works out itself (``System.resolved_settings``): they follow from
# the others, so they never name a group (``report.md`` lists them)
DERIVED = ("system.velocity_limit",)
_MISSING = object()


@dataclass
class Job:
    """One job of a sweep: its run dir, config, description, records and status."""

    path: Path
    tree: dict[str, Any]               # its config (resolved where glx wrote it)
    description: RunDescription | None
    records: list[Record]
    status: str                        # complete | incomplete | failed
    message: str = ""

    @cached_property
    def config(self) -> dict[str, Any]:
        """The settings, flattened: ``{"model.fit_starts": 3, ...}``."""
        return flatten_config(self.tree)

    @property
    def system(self) -> str:
        if self.description is not None and self.description.system_name:
            return self.description.system_name
        return str(self.config.get("system_name") or self.config.get("system._target_", "?"))

    @property
    def method(self) -> str:
        """The method's label (``Method.label``)."""
        if self.description is not None and self.description.method:
            return self.description.method
        return str(self.config.get("method._target_", "?")).rsplit(".", 1)[-1].lower()

    @property
    def order(self) -> int:
        return self.description.order if self.description is not None else 1000

    @property
    def seed(self) -> int:
        return int(self.config["seed"])


@dataclass
class Group:
    """Complete runs of one system with equal settings (seeds aside)."""

    system: str
    label: str
    method: str
    settings: dict[str, Any]           # the settings that tell this group from the others
    runs: list[Job] = field(default_factory=list)

    @property
    def iterations(self) -> list[int]:
        return [r.iteration for r in self.runs[0].records]

    @property
    def samples(self) -> list[float]:
        """The number of samples at each iteration, mean over the runs."""
        return [statistics.fmean(r.records[k].n_samples for r in self.runs)
                for k in range(len(self.iterations))]

    def series(self, tag: str) -> list[list[float]]:
        """``tag`` ("onestep_rmse/theta", "exploration_ratio") per run, per iteration."""
        return [[r.value(tag) for r in run.records] for run in self.runs]

    def per_iteration(self, tag: str) -> list[list[float]]:
        """``tag`` per iteration, one value per run."""
        return [list(v) for v in zip(*self.series(tag), strict=True)]

    def mean_std(self, tag: str) -> tuple[list[float], list[float]]:
        per_iter = self.per_iteration(tag)
        return [statistics.fmean(v) for v in per_iter], [std(v) for v in per_iter]

    def final(self, tag: str) -> dict[int, float]:
        """``{seed: the final record's value}``."""
        return {r.seed: r.records[-1].value(tag) for r in self.runs}


@dataclass
class Sweep:
    """The jobs under a directory, and their complete runs grouped per system."""

    root: Path
    runs: list[Job]
    groups: dict[str, list[Group]]     # system -> groups
    later: dict[str, dict[str, Any]] = field(default_factory=dict)  # system -> later_settings

    def jobs(self, status: str, system: str | None = None) -> list[Job]:
        return [r for r in self.runs if r.status == status
                and (system is None or r.system == system)]

    def description(self, system: str) -> RunDescription | None:
        """The description of the system's runs (names, units), from its first run."""
        for g in self.groups.get(system, []):
            for r in g.runs:
                if r.description is not None:
                    return r.description
        return None

    def dims(self, system: str) -> list[str]:
        """The system's GP-state dimensions, in state order."""
        desc = self.description(system)
        if desc is not None:
            return list(desc.feature_names)
        return list(self.groups[system][0].runs[0].records[-1].onestep_rmse)

    def units(self, system: str) -> dict[str, str]:
        desc = self.description(system)
        return desc.units if desc is not None else {}

    def labels(self, system: str) -> dict[str, str]:
        """Each dimension's name for figures (``System.feature_labels``)."""
        desc = self.description(system)
        return desc.labels if desc is not None else {d: d for d in self.dims(system)}


def std(values: Any) -> float:
    return statistics.stdev(values) if len(values) > 1 else 0.0


def job(run_dir: str | Path) -> Job:
    """The job in ``run_dir``: its config, description, records and status."""
    run = RunDir(run_dir)
    config, description = run.config(), run.description()
    try:
        records = run.records()
    except ValueError:  # a line cut short by a kill
        records = []
    n_iter = int(config.get("n_iter", 0))
    if reached_the_end(records, n_iter):
        return Job(run.path, config, description, records, "complete")
    if description is not None and description.status in ("failed", "refused"):
        return Job(run.path, config, description, records, "failed", description.message)
    if not records:
        why = ("interrupted before its first iteration" if description is not None
               and description.status == "interrupted" else
               "no iteration recorded (still running, or stopped before its first iteration)")
        return Job(run.path, config, description, [], "incomplete", why)
    return Job(run.path, config, description, records, "incomplete",
               f"{records[-1].iteration} of {n_iter} iterations (stopped, or still running)")


def _label(method: str, settings: dict[str, Any]) -> str:
    extra = ", ".join(f"{k}={v}" for k, v in sorted(settings.items()) if k != "method._target_")
    return f"{method} ({extra})" if extra else method


def _settings(run: Job) -> dict[str, Any]:
    return {k: v for k, v in run.config.items() if k not in NOT_SETTINGS
            and not k.startswith(COPIES) and not k.startswith(DERIVED)}


def later_settings(runs: list[Job]) -> dict[str, Any]:
    """The settings some runs' configs lack because glx added them after those runs,
    which every run that has them holds at its default (``glx.config.glx_defaults``; a
    method's own setting, at its ``conf/method/`` file's, which every run's method must
    have): glx adds a setting with a default that keeps what it did before, so the older
    runs lack at most the records it adds, and it tells no group from another. A setting
    absent from some runs and off its default in others still splits them."""
    every = [_settings(r) for r in runs]
    defaults, options = glx_defaults(), set(group_options("method"))
    own = {m: flatten_config(group_file("method", m), "method.")
           for m in {r.method for r in runs} if m in options}

    def default(key: str, method: str) -> Any:
        if not key.startswith("method."):
            return defaults.get(key, _MISSING)
        return own.get(method, {}).get(key, _MISSING)

    out = {}
    for key in sorted({k for s in every for k in s}):
        values = {json.dumps(s[key], sort_keys=True) for s in every if key in s}
        if len(values) != 1 or all(key in s for s in every):
            continue
        value = next(s[key] for s in every if key in s)
        if all(default(key, m) == value for m in {r.method for r in runs}):
            out[key] = value
    return out


def group_runs(runs: list[Job], later: dict[str, Any]) -> list[Group]:
    """Group one system's complete runs by every setting that differs (seed aside; the
    runs' ``later_settings``, ``later``, aside)."""
    every = [{k: v for k, v in _settings(r).items() if k not in later} for r in runs]
    # a setting that is each run's own seed (``reference_seed: ${seed}``) is the seed
    seeds: dict[str, list[tuple[int, dict[str, Any]]]] = defaultdict(list)
    for r, s in zip(runs, every, strict=True):
        seeds[r.method].append((r.seed, s))
    for pairs in (p for p in seeds.values() if len({seed for seed, _ in p}) > 1):
        own = {k for k in pairs[0][1] if all(s.get(k) == seed for seed, s in pairs)}
        for _, s in pairs:
            for k in own:
                del s[k]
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
    order: dict[str, int] = {}
    for r, s in zip(runs, every, strict=True):
        named = {k: s.get(k) for k in shown}
        label = _label(r.method, named)
        groups.setdefault(label, Group(r.system, label, r.method, named)).runs.append(r)
        order[label] = r.order
    return sorted(groups.values(), key=lambda g: (order[g.label], g.label))


def load_sweep(root: str | Path) -> Sweep:
    """The jobs under ``root`` (a sweep dir, or a parent of several)."""
    root = Path(root)
    dirs = {p.parent.parent if p.parent.name == HYDRA else p.parent
            for p in root.rglob(CONFIG)}
    runs = [job(d) for d in sorted(dirs)]
    groups, later = {}, {}
    for system in sorted({r.system for r in runs if r.status == "complete"}):
        complete = [r for r in runs if r.status == "complete" and r.system == system]
        later[system] = later_settings(complete)
        groups[system] = group_runs(complete, later[system])
    return Sweep(root, runs, groups, later)
