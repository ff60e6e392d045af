"""Thin run logging: TensorBoard scalars plus an exact JSON-lines record."""

from __future__ import annotations

import json
import resource
import time
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

from torch.utils.tensorboard import SummaryWriter

PHASES = ("fit", "plan", "execute", "evaluate")


@contextmanager
def phase_timer(times: dict[str, float], phase: str) -> Iterator[None]:
    """Add the wall time of the block to ``times[phase]`` (seconds)."""
    start = time.perf_counter()
    try:
        yield
    finally:
        times[phase] = times.get(phase, 0.0) + time.perf_counter() - start


def peak_rss_mb() -> float:
    """Peak resident memory of this process so far, in MiB."""
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0


def flatten(record: dict[str, Any], prefix: str = "") -> dict[str, float]:
    """Nested numeric dict -> ``{"onestep_rmse/theta": v, ...}``; non-numbers dropped."""
    out: dict[str, float] = {}
    for key, value in record.items():
        tag = f"{prefix}{key}"
        if isinstance(value, dict):
            out.update(flatten(value, f"{tag}/"))
        elif isinstance(value, bool):
            out[tag] = float(value)
        elif isinstance(value, int | float):
            out[tag] = float(value)
    return out


class RunLogger:
    """Writes one record per iteration to ``metrics.jsonl`` and ``tb/``.

    ``metrics.jsonl`` is the exact record (TensorBoard stores float32).

    Args:
        output_dir: the run dir.
        keep_before: ``None`` starts a fresh ``metrics.jsonl``; an iteration number
            keeps the records of earlier iterations (a resumed run) and drops any
            later ones, which an interrupted iteration may have left. The kept
            records are ``self.records``.
    """

    def __init__(self, output_dir: str | Path, keep_before: int | None = None) -> None:
        self.dir = Path(output_dir)
        self.dir.mkdir(parents=True, exist_ok=True)
        self.metrics_path = self.dir / "metrics.jsonl"
        self.records: list[dict[str, Any]] = []
        if keep_before is not None and self.metrics_path.exists():
            self.records = [r for r in read_metrics(self.metrics_path)
                            if r["iteration"] < keep_before]
            self.metrics_path.write_text("".join(json.dumps(r) + "\n" for r in self.records))
        else:
            self.metrics_path.unlink(missing_ok=True)
        self.writer = SummaryWriter(log_dir=str(self.dir / "tb"))

    def log(self, record: dict[str, Any]) -> None:
        step = int(record["iteration"])
        self.records.append(record)
        with self.metrics_path.open("a") as fh:
            fh.write(json.dumps(record) + "\n")
        for tag, value in flatten(record).items():
            if tag != "iteration":
                self.writer.add_scalar(tag, value, step)
        self.writer.flush()

    def hparams(self, hparams: dict[str, Any], final: dict[str, Any]) -> None:
        """Run-level hyperparameters with the final metrics, in this run's folder."""
        self.writer.add_hparams({k: v for k, v in hparams.items()
                                 if isinstance(v, int | float | str | bool)},
                                {f"final/{k}": v for k, v in flatten(final).items()},
                                run_name=".")

    def close(self) -> None:
        self.writer.close()


def read_metrics(path: str | Path) -> list[dict[str, Any]]:
    """The records of a run's ``metrics.jsonl``."""
    with Path(path).open() as fh:
        return [json.loads(line) for line in fh if line.strip()]
