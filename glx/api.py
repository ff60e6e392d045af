"""glx from Python: compose a run's config, run an experiment, resume one.

The documented way to use glx from a notebook, a script or a test::

    import glx
    run = glx.experiment(["method=iglob", "system=reacher3", "seed=3", "n_iter=2"])
    run.records[-1].onestep_rmse          # {dimension: RMSE} of the last iteration
    mean, var = run.model.predict(run.system.features(run.system.x0)[None],
                                  run.system.u_max[None])
    run = glx.resume(run.run_dir, n_iter=4)   # two more iterations

The overrides are the command line's (``python -m glx <overrides>``); the run writes
the same files as from the command line (``glx.outputs``).
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

from omegaconf import DictConfig, OmegaConf, open_dict

from glx.config import PRIMARY

if TYPE_CHECKING:
    from glx.models.base import DynamicsModel
    from glx.outputs import Record, RunDescription
    from glx.systems.base import System


def compose(overrides: Sequence[str] = ()) -> DictConfig:
    """The config ``python -m glx <overrides>`` would run, composed from glx's ``conf/``.

    Example::

        cfg = glx.compose(["system=reacher3", "method=iglob", "seed=3"])

    Args:
        overrides: Hydra overrides, as on the command line.
    """
    from hydra import compose as hydra_compose
    from hydra import initialize_config_module
    from hydra.core.global_hydra import GlobalHydra

    if GlobalHydra.instance().is_initialized():  # e.g. inside a Hydra app or a test
        return hydra_compose(config_name=PRIMARY, overrides=list(overrides))
    with initialize_config_module(config_module="glx.conf", version_base="1.3"):
        return hydra_compose(config_name=PRIMARY, overrides=list(overrides))


@dataclass(frozen=True)
class Run:
    """A finished (or extended) run: its dir, config, records, system and last model."""

    run_dir: Path
    config: DictConfig
    records: list[Record]
    system: System
    model: DynamicsModel

    @property
    def description(self) -> RunDescription:
        """What the run was (``run.json``): names, units, the method, how it ended."""
        from glx.outputs import RunDir

        return RunDir(self.run_dir).description()

    @property
    def score(self) -> float:
        """The final one-step score (``Record.onestep_score``; lower is better)."""
        return float(self.records[-1].onestep_score)


def default_run_dir(cfg: DictConfig) -> Path:
    """``outputs/runs/<time>_<method>_<system>_seed<k>`` under the working directory, as
    the command line names a run dir (``conf/config.yaml``)."""
    from hydra.utils import get_class

    from glx.config import run_name

    label = get_class(cfg.method._target_).label
    stamp = time.strftime("%Y-%m-%d_%H-%M-%S")
    return Path("outputs/runs") / f"{stamp}_{run_name(label, cfg.system_name, cfg.seed)}"


def _finished(run_dir: Path) -> Run:
    from glx.outputs import RunDir, load_run

    system, model, config = load_run(run_dir)
    return Run(Path(run_dir), config, RunDir(run_dir).records(), system, model)


def experiment(overrides: Sequence[str] = (), run_dir: str | Path | None = None) -> Run:
    """Run one experiment with the command line's overrides; return what it made.

    Args:
        overrides: as for ``python -m glx`` (``["method=mi", "system=reacher2"]``).
        run_dir: where its files go (default: ``default_run_dir``, which does not exist
            yet). ``resume=auto`` in the overrides continues a run dir's checkpoint.
    """
    from glx.run import run

    cfg = compose(overrides)
    out = Path(run_dir) if run_dir is not None else default_run_dir(cfg)
    run(cfg, out)
    return _finished(out)


def check(overrides: Sequence[str] = ()) -> DictConfig:
    """Compose a run's config and build its components (system, model, method, evaluation
    sets) without running it: every refusal ``python -m glx`` would give before any work
    is raised here as ``glx.errors.UsageError`` (one line). Returns the config.

    Args:
        overrides: as for ``experiment``.
    """
    from glx.build import build

    cfg = compose(overrides)
    build(cfg)
    return cfg


def check_variants(overrides: Sequence[str], variants: Sequence[Sequence[str]]) -> None:
    """``check(overrides)``, then each variant's model and method (``overrides`` plus the
    variant's) built for the same system — its horizons, its closed-loop refusals —
    without building the system again. A refusal is a ``glx.errors.UsageError`` naming
    the variant's overrides.
    """
    from glx.build import build, build_planning
    from glx.errors import UsageError

    system = build(compose(overrides)).system
    for variant in variants:
        try:
            build_planning(compose([*overrides, *variant]), system)
        except UsageError as err:
            raise UsageError(f"{' '.join(variant)}: {err}") from None


def resume(run_dir: str | Path, n_iter: int | None = None) -> Run:
    """Continue the run in ``run_dir`` with its own settings (its ``config.yaml``).

    Args:
        n_iter: a larger iteration count extends a finished run; ``None`` finishes
            an interrupted one.
    """
    from glx.outputs import CONFIG
    from glx.run import run

    run_dir = Path(run_dir)
    if not (run_dir / CONFIG).is_file():
        raise FileNotFoundError(f"{run_dir} holds no {CONFIG}: not a glx run dir")
    cfg = OmegaConf.load(run_dir / CONFIG)
    with open_dict(cfg):
        cfg.resume = True
        if n_iter is not None:
            cfg.n_iter = int(n_iter)
    run(cfg, run_dir)
    return _finished(run_dir)
