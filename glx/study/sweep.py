"""The study's runs: every method × seeds on each system, resumable, then the reports.

Each (system, method) cell is one Hydra sweep of ``python -m glx -m`` over the seeds
still to run (two jobs at a time on the joblib launcher by default, one torch thread
each), into ``results/<system>/runs[_<ablation>]/<method>_seed<k>/``. A run has finished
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
from glx.study.runs import ABLATIONS, run_name, runs_dir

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


def cell_command(system: str, method: str, seeds: Sequence[int], runs: Path,
                 extra: Sequence[str] = (), jobs: int = 2) -> list[str]:
    """The ``python -m glx -m`` command of one cell's remaining seeds."""
    return [sys.executable, "-m", "glx", "-m", f"system={system}", f"method={method}",
            f"seed={','.join(str(s) for s in seeds)}", *extra, "resume=auto",
            "torch_threads=1", "progress=false", f"hydra.sweep.dir={runs}",
            "hydra.sweep.subdir=${hydra:runtime.choices.method}_seed${seed}",
            "hydra/launcher=joblib", f"hydra.launcher.n_jobs={jobs}"]


def run_study(systems: Sequence[str], methods: Sequence[str], seeds: Sequence[int], *,
              results: Path, ablation: str | None = None, jobs: int = 2,
              extra: Sequence[str] = (), reports: bool = True) -> int:
    """Run every cell still to run, then the reports; the number of cells that failed.

    Args:
        ablation: a key of ``ABLATIONS`` (its model setting, its own runs dir).
        extra: further overrides for every run.
        reports: write each system's report and the docs afterwards.
    """
    if ablation is not None and ablation not in ABLATIONS:
        raise ValueError(f"ablation must be one of {', '.join(ABLATIONS)}, got {ablation!r}")
    setting = [ABLATIONS[ablation]] if ablation else []
    env = {**os.environ, "MUJOCO_GL": "disable", "OMP_NUM_THREADS": "1",
           "MKL_NUM_THREADS": "1"}
    failed = 0
    for system in systems:
        runs = runs_dir(results, system, ablation)
        for method in methods:
            left = todo(runs, method, seeds)
            label = f"{system}{' ' + ablation if ablation else ''} {method}"
            if not left:
                print(f"{label}: all seeds done", flush=True)
                continue
            print(f"{label}: seeds {','.join(map(str, left))}", flush=True)
            cmd = cell_command(system, method, left, runs, [*setting, *extra], jobs)
            failed += subprocess.run(cmd, env=env, check=False).returncode != 0
        if reports:
            from glx.report.__main__ import main as report

            mark = [] if system == "cartpole" else ["--mark", INFO_MARK]
            out = results / system / (ablation or "")
            report([str(runs), "--out", str(out), *mark])
    return failed
