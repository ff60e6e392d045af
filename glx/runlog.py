"""Thin run logging: the exact JSON-lines record plus TensorBoard scalars and HParams."""

from __future__ import annotations

import json
import logging
import resource
import time
from collections.abc import Iterator
from contextlib import contextmanager
from typing import Any

from omegaconf import DictConfig, OmegaConf
from torch.utils.tensorboard import SummaryWriter
from torch.utils.tensorboard.summary import hparams as hparams_summaries

from glx.config import flatten_config
from glx.io import atomic_write
from glx.outputs import METRICS, TENSORBOARD, Record, RunDir

HPARAM_METRICS = ("onestep_rmse", "longterm_rmse", "exploration_ratio")
log = logging.getLogger("glx.run")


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


def flatten(record: dict[str, Any], prefix: str = "",
            list_names: dict[str, list[str]] | None = None) -> dict[str, float]:
    """Nested numeric dict -> ``{"onestep_rmse/theta": v, ...}``; non-numbers dropped.

    A list of numbers under a key of ``list_names`` whose names it matches in length is
    kept, one tag per name (``fit/lengthscale/y/ydot``); other lists are dropped.
    """
    out: dict[str, float] = {}
    list_names = list_names or {}
    for key, value in record.items():
        tag = f"{prefix}{key}"
        if isinstance(value, dict):
            out.update(flatten(value, f"{tag}/", list_names))
        elif isinstance(value, list) and tag.split("/")[1:2] and any(
                part in list_names for part in tag.split("/")):
            names = next(list_names[p] for p in tag.split("/") if p in list_names)
            if len(names) == len(value) and all(isinstance(v, int | float) for v in value):
                out.update({f"{tag}/{n}": float(v) for n, v in zip(names, value, strict=True)})
        elif isinstance(value, bool):
            out[tag] = float(value)
        elif isinstance(value, int | float):
            out[tag] = float(value)
    return out


def config_hparams(cfg: DictConfig) -> dict[str, str | float | bool]:
    """A run's settings as TensorBoard HParams: every scalar of the resolved config.

    Covers the system (by ``system_name`` and its options), model, method (its
    horizons included; its ``planner`` copy is left out, being ``planner.*``),
    planner, seed and loop lengths; lists and ``None`` become strings. Under Hydra,
    ``overrides`` holds the launch's command-line overrides.
    """
    resolved = OmegaConf.to_container(cfg, resolve=True)
    tree = {k: resolved[k] for k in ("system_name", "seed", "n_iter", "rollout_length",
                                     "system", "model", "method", "planner")}
    tree["method"].pop("planner", None)
    out: dict[str, str | float | bool] = {
        k: json.dumps(v) if v is None else v for k, v in flatten_config(tree).items()}
    try:
        from hydra.core.hydra_config import HydraConfig
        out["overrides"] = " ".join(HydraConfig.get().overrides.task)
    except ValueError:  # not launched by Hydra (tests, the Python API)
        pass
    return out


class RunLogger:
    """Writes one ``Record`` per iteration to ``metrics.jsonl`` and ``tb/``.

    ``metrics.jsonl`` is the exact record (TensorBoard stores float32).

    With ``hparams`` (``config_hparams``), TensorBoard's HParams tab lists the run:
    its settings are written with the first record, and its metrics are the
    per-dimension ``onestep_rmse``, ``longterm_rmse`` and ``exploration_ratio``
    scalars, so they show the latest iteration while the run goes on.

    Args:
        run_dir: the run dir.
        hparams: the run's settings for the HParams tab (``None``: none).
        list_names: names for the entries of numeric lists in records, by key (the
            model's inputs for ``lengthscale``), so that TensorBoard shows them.
        keep_before: ``None`` starts a fresh ``metrics.jsonl``; an iteration number
            keeps the records of earlier iterations (a resumed run) and drops any
            later ones, which an interrupted iteration may have left. The kept
            records are ``self.records``.
    """

    def __init__(self, run_dir: RunDir, keep_before: int | None = None,
                 hparams: dict[str, Any] | None = None,
                 list_names: dict[str, list[str]] | None = None) -> None:
        run_dir.path.mkdir(parents=True, exist_ok=True)
        self.metrics_path = run_dir / METRICS
        self.records: list[Record] = []
        if keep_before is not None and self.metrics_path.exists():
            self.records = [r for r in run_dir.records() if r.iteration < keep_before]
            kept = "".join(json.dumps(r.to_json()) + "\n" for r in self.records)
            atomic_write(self.metrics_path, lambda fh: fh.write(kept), mode="w")
        else:
            self.metrics_path.unlink(missing_ok=True)
        self.writer = SummaryWriter(log_dir=str(run_dir / TENSORBOARD))
        self._hparams, self._hparams_end = hparams, None
        self._list_names = list_names or {}

    def log(self, record: Record) -> None:
        """Append one iteration's record; print its summary line to the run's log."""
        step = record.iteration
        self.records.append(record)
        data = record.to_json()
        with self.metrics_path.open("a") as fh:
            fh.write(json.dumps(data) + "\n")
        scalars = flatten(data, list_names=self._list_names)
        if self._hparams is not None and self._hparams_end is None:
            metrics = {t: 0.0 for t in scalars if t.split("/")[0] in HPARAM_METRICS}
            exp, start, self._hparams_end = hparams_summaries(self._hparams, metrics)
            self.writer.file_writer.add_summary(exp)
            self.writer.file_writer.add_summary(start)
        for tag, value in scalars.items():
            if tag != "iteration":
                self.writer.add_scalar(tag, value, step)
        self.writer.flush()
        if step > 0:
            t = record.time
            log.info("iter %d n=%d onestep_rmse=%s longterm_rmse=%s explore=%.3g "
                     "entropy=%.2f plan=%.1fs fit=%.1fs", step, record.n_samples,
                     _fmt(record.onestep_rmse), _fmt(record.longterm_rmse),
                     record.exploration_ratio, record.entropy_sum, t["plan"], t["fit"])

    def finish(self) -> None:
        """Mark the run finished in the HParams tab (its session ends)."""
        if self._hparams_end is not None:
            self.writer.file_writer.add_summary(self._hparams_end)
            self.writer.flush()

    def close(self) -> None:
        self.writer.close()


def _fmt(values: dict[str, float]) -> str:
    return "{" + ", ".join(f"{k}: {v:.3g}" for k, v in values.items()) + "}"
