"""The seeds of one study cell that have not finished (for ``benchmarks/study.sh``).

    python benchmarks/study_todo.py RUNS_DIR METHOD 0,1,2,...   # prints e.g. "3,7"

A run ``RUNS_DIR/<method>_seed<k>`` has finished when its ``metrics.jsonl`` holds
the record of the last iteration its config asks for (``glx.outputs.is_complete``).
"""

from __future__ import annotations

import sys
from pathlib import Path

from glx.outputs import is_complete


def main(runs: str, method: str, seeds: str) -> str:
    return ",".join(s for s in seeds.split(",")
                    if not is_complete(Path(runs) / f"{method}_seed{s}"))


if __name__ == "__main__":
    print(main(*sys.argv[1:4]))
