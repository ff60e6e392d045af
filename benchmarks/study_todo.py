"""The seeds of one study cell that have not finished (for ``benchmarks/study.sh``).

    python benchmarks/study_todo.py RUNS_DIR METHOD 0,1,2,...   # prints e.g. "3,7"

A run ``RUNS_DIR/<method>_seed<k>`` has finished when its ``metrics.jsonl``
holds the record of the last iteration its ``config.yaml`` asks for.
"""

from __future__ import annotations

import sys
from pathlib import Path

from omegaconf import OmegaConf

from glx.logging import read_metrics


def finished(run: Path) -> bool:
    """Whether the run dir ``run`` holds a complete run."""
    metrics, config = run / "metrics.jsonl", run / "config.yaml"
    if not (metrics.is_file() and config.is_file()):
        return False
    try:
        records = read_metrics(metrics)
    except ValueError:  # a line cut short by a kill: the run resumes and rewrites it
        return False
    return bool(records) and records[-1]["iteration"] >= int(OmegaConf.load(config).n_iter)


def main(runs: str, method: str, seeds: str) -> str:
    return ",".join(s for s in seeds.split(",")
                    if not finished(Path(runs) / f"{method}_seed{s}"))


if __name__ == "__main__":
    print(main(*sys.argv[1:4]))
