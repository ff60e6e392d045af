"""The study's runs: every method × seeds on each system, resumable, then the reports.

Each (system, method) cell is one Hydra sweep of ``python -m glx -m`` over the seeds
still to run (two jobs at a time on the joblib launcher by default, one torch thread
each), into ``results/<system>/runs[_<setting>]/<method>_seed<k>/``. A run has finished
when its ``metrics.jsonl`` holds the record of the last iteration its config asks for
(``glx.outputs.is_complete``): a re-launch runs only the other seeds, and an interrupted
one continues from its checkpoint (``resume=auto``). Then, per system, the report
(``python -m glx.report``: ``report.md``, CSVs, the paper's figures) and the docs
(``glx.study.paper.write_docs``).
"""

from __future__ import annotations

import os
import subprocess
import sys
from collections.abc import Sequence
from pathlib import Path

from glx.outputs import is_complete
from glx.study.runs import SETTINGS, run_name, runs_dir

#: where a sweep's runs go: this machine's joblib pool, or a Slurm cluster
LAUNCHERS = ("joblib", "slurm")
#: the paper ran Info for 4 iterations on the reachers (memory): marked in their figures
INFO_MARK = "4:the paper's Info stops (memory)"


def parse_seeds(text: str) -> list[int]:
    """``"0-19"`` or ``"3,5,8"`` as a list of seeds; a one-line ``ValueError`` otherwise."""
    try:
        if "-" in text:
            first, last = (int(v) for v in text.split("-"))
            return list(range(first, last + 1))
        return [int(v) for v in text.split(",")]
    except ValueError:
        raise ValueError(f"seeds must be a range a-b or a list a,b,c of integers, got "
                         f"{text!r}") from None


def todo(runs: Path, method: str, seeds: Sequence[int]) -> list[int]:
    """The seeds of one cell whose run has not finished."""
    return [s for s in seeds if not is_complete(Path(runs) / run_name(method, s))]


def cell_command(overrides: Sequence[str], seeds: Sequence[int], runs: Path,
                 jobs: int = 2, launcher: str = "joblib") -> list[str]:
    """The ``python -m glx -m`` command of one cell's remaining seeds: its ``overrides``
    (system, method, settings) on ``seeds``, into ``<runs>/<method>_seed<k>``.

    Args:
        launcher: ``joblib`` (``jobs`` runs at a time on this machine) or ``slurm``
            (``conf/hydra/launcher/slurm.yaml``: one cluster job per run).
    """
    if launcher not in LAUNCHERS:
        raise ValueError(f"launcher must be one of {', '.join(LAUNCHERS)}, got {launcher!r}")
    parallel = [f"hydra.launcher.n_jobs={jobs}"] if launcher == "joblib" else []
    return [sys.executable, "-m", "glx", "-m", *overrides,
            f"seed={','.join(str(s) for s in seeds)}", "resume=auto",
            "torch_threads=1", "progress=false", f"hydra.sweep.dir={runs}",
            "hydra.sweep.subdir=${hydra:runtime.choices.method}_seed${seed}",
            f"hydra/launcher={launcher}", *parallel]


def run_cell(label: str, overrides: Sequence[str], method: str, seeds: Sequence[int],
             runs: Path, jobs: int = 2, launcher: str = "joblib") -> bool:
    """Run one cell's seeds still to run; whether every one of them finished."""
    left = todo(runs, method, seeds)
    if not left:
        print(f"{label}: all seeds done", flush=True)
        return True
    print(f"{label}: seeds {','.join(map(str, left))}", flush=True)
    env = {**os.environ, "MUJOCO_GL": "disable", "OMP_NUM_THREADS": "1",
           "MKL_NUM_THREADS": "1"}
    subprocess.run(cell_command(overrides, left, runs, jobs, launcher), env=env, check=False)
    return not todo(runs, method, seeds)


def run_study(systems: Sequence[str], methods: Sequence[str], seeds: Sequence[int], *,
              results: Path, setting: str | None = None, jobs: int = 2,
              extra: Sequence[str] = (), reports: bool = True) -> int:
    """Run every cell still to run, then the reports; the number of cells not finished.

    Args:
        setting: a key of ``SETTINGS`` (its overrides, its own runs dir).
        extra: further overrides for every run.
        reports: write each system's report and the docs afterwards.
    """
    if setting is not None and setting not in SETTINGS:
        raise ValueError(f"setting must be one of {', '.join(SETTINGS)}, got {setting!r}")
    overrides = [SETTINGS[setting]] if setting else []
    failed = 0
    for system in systems:
        runs = runs_dir(results, system, setting)
        for method in methods:
            label = f"{system}{' ' + setting if setting else ''} {method}"
            failed += not run_cell(label, [f"system={system}", f"method={method}",
                                           *overrides, *extra], method, seeds, runs, jobs)
        if reports:
            from glx.report.__main__ import main as report

            mark = [] if system == "cartpole" else ["--mark", INFO_MARK]
            out = results / system / (setting or "")
            report([str(runs), "--out", str(out), *mark])
    return failed


def run_bench(suite, results: Path, jobs: int = 2, launcher: str = "joblib") -> int:
    """Run every task × entry × seed of a suite (``glx.study.suite.Suite``) still to run,
    into ``<results>/<task>/runs[_<setting>]/``; the number of cells not finished."""
    failed = 0
    for task in suite.tasks:
        for entry in suite.entries:
            failed += not run_cell(f"{task.name} {entry.name}",
                                   [*task.overrides, *entry.overrides], entry.method,
                                   task.seeds, entry.runs(results, task), jobs, launcher)
    return failed
