"""The one home of a run's outputs: the run dir's files, its records and its description.

A run dir (``outputs/runs/...``) holds

=================  ==========================================================
``config.yaml``    the resolved config of the run (``CONFIG``)
``run.json``       what the run is, for readers that must not rebuild it: the
                   system's name, GP-state and box coordinate names and units, the
                   method's label and family, and how the run ended
                   (``RunDescription``, ``DESCRIPTION``)
``metrics.jsonl``  one ``Record`` per iteration (``METRICS``)
``tb/``            the same scalars for TensorBoard (``TENSORBOARD``)
``data.npz``       every transition (``glx.data.Transitions``, ``DATA``)
``paths.npz``      per iteration, the executed and the model-predicted paths, the
                   method's planned segment and its target (``glx.data.Paths``,
                   ``PATHS``)
``model.pt``       the last fitted model (``DynamicsModel.save``, ``MODEL``)
``checkpoint.pt``  what ``resume=true`` needs after an iteration (``CHECKPOINT``)
``.hydra/``        Hydra's files of the launch that started the run
=================  ==========================================================

Everything that writes or reads one of these files goes through this module: the
loop and its logger write, the report, the notebook and the benchmarks read
(``RunDir``), and nothing downstream ever rebuilds a system to learn what a run was.
"""

from __future__ import annotations

import dataclasses
import json
import shutil
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any, NamedTuple

import yaml

from glx.io import atomic_write

if TYPE_CHECKING:
    from omegaconf import DictConfig

    from glx.data import Paths
    from glx.models.base import DynamicsModel
    from glx.systems.base import System

CONFIG, DESCRIPTION, METRICS = "config.yaml", "run.json", "metrics.jsonl"
TENSORBOARD, DATA, MODEL, CHECKPOINT = "tb", "data.npz", "model.pt", "checkpoint.pt"
PATHS = "paths.npz"
HYDRA = ".hydra"
HYDRA_CONFIG = f"{HYDRA}/config.yaml"  # Hydra's copy of the launch's config
HYDRA_OVERRIDES = f"{HYDRA}/overrides.yaml"  # the launch's command-line overrides
#: the record families that hold one value per GP-state dimension (eqs. 20-24)
DIMENSION_METRICS = ("onestep_rmse", "onestep_mape", "longterm_rmse", "longterm_mape")
#: the record's one-number metrics (eqs. 25, 26)
SCALAR_METRICS = ("exploration_ratio", "entropy_sum")
#: one number per model: mean over dimensions of RMSE / the evaluation targets' spread
SCORES = ("onestep_score", "longterm_score")
#: the timed phases of an iteration (``Record.time``)
PHASES = ("fit", "plan", "execute", "evaluate")
#: ``plan.target_reached``: the executed rollout came this close to the target, in box
#: half-widths (the distance of ``plan.target_closest_distance``)
REACHED_WITHIN = 0.25
#: the record's values that measure the machine, not the run (they differ between reruns)
MACHINE_KEYS = ("time", "wall_s", "peak_rss_mb")


@dataclass(frozen=True)
class Record:
    """One iteration of a run, one line of ``metrics.jsonl``.

    Iteration ``i`` scores the model refitted on D_init plus ``i`` explored
    rollouts; iteration 0 (``eval_initial=true``) scores the D_init model and has
    no ``entropy_sum``, ``plan``, ``execute`` or ``fit``.

    Attributes:
        iteration, n_samples: the iteration and the transitions the model saw.
        onestep_rmse, onestep_mape, longterm_rmse, longterm_mape: ``{dimension:
            value}`` (eqs. 20, 21, 23, 24).
        exploration_ratio: eq. 25 over every state visited so far.
        onestep_score, longterm_score: the mean over dimensions of the RMSE divided by
            the standard deviation of the evaluation's true values (``Evaluator.score``;
            lower is better; ``python -m glx`` returns the final one for sweepers).
        onestep_nlpd: the one-step negative log predictive density per dimension
            (``metrics.nlpd``: accuracy and calibration together).
        calibration: the one-step standardised errors binned by distance from the
            training inputs (``metrics.calibration``: ``edges``, ``n``, ``rms_z``).
        reachable_onestep_rmse, reachable_onestep_nlpd, reachable_longterm_rmse,
        reachable_onestep_score, reachable_longterm_score: the same measures on states
            the system visits (``glx.evaluation.reachable``), beside the paper's box.
        entropy_sum: eq. 26 along the rollout just explored, under the model that
            planned it.
        plan: the method's planning record (``Method`` and ``Proposal.info``).
        execute: ``steps`` kept and whether the true system ``stopped`` (diverged).
        fit: the refit's report (``DynamicsModel.fit``); ``fit_init``: the fit on
            D_init (first record only).
        time: seconds per phase (``PHASES``); wall_s: seconds since the run began;
            peak_rss_mb: the process's peak memory.
    """

    iteration: int
    n_samples: int
    onestep_rmse: dict[str, float]
    onestep_mape: dict[str, float]
    longterm_rmse: dict[str, float]
    longterm_mape: dict[str, float]
    exploration_ratio: float
    onestep_score: float | None = None
    longterm_score: float | None = None
    onestep_nlpd: dict[str, float] | None = None
    calibration: dict[str, list] | None = None
    reachable_onestep_rmse: dict[str, float] | None = None
    reachable_onestep_nlpd: dict[str, float] | None = None
    reachable_longterm_rmse: dict[str, float] | None = None
    reachable_onestep_score: float | None = None
    reachable_longterm_score: float | None = None
    entropy_sum: float | None = None
    plan: dict[str, Any] | None = None
    execute: dict[str, Any] | None = None
    fit: dict[str, Any] | None = None
    fit_init: dict[str, Any] | None = None
    time: dict[str, float] = field(default_factory=dict)
    wall_s: float | None = None
    peak_rss_mb: float | None = None

    def to_json(self) -> dict[str, Any]:
        """The record as ``metrics.jsonl`` stores it (fields that are ``None`` left out)."""
        return {f.name: getattr(self, f.name) for f in dataclasses.fields(self)
                if getattr(self, f.name) is not None}

    @classmethod
    def from_json(cls, data: dict[str, Any]) -> Record:
        """A record read back (keys this version does not know are ignored)."""
        names = {f.name for f in dataclasses.fields(cls)}
        return cls(**{k: v for k, v in data.items() if k in names})

    def value(self, tag: str) -> float:
        """One number by its tag: ``"onestep_rmse/theta"``, ``"exploration_ratio"``."""
        family, _, dim = tag.partition("/")
        value = getattr(self, family)
        return float(value[dim] if dim else value)

    @property
    def in_loop_seconds(self) -> float:
        """The iteration's fit, plan, execute and evaluate seconds, summed."""
        return sum(float(self.time.get(p, 0.0)) for p in PHASES)


@dataclass(frozen=True)
class RunDescription:
    """What a run is, written to ``run.json`` when it starts and updated when it ends.

    Attributes:
        system_name: ``system_name`` of the config (``cartpole``, ``dmc:reacher/easy``).
        feature_names, feature_units, feature_labels: the GP-state dimensions (the
            record's dimension keys), their units (``""``: none) and their names for
            figures (``System.feature_labels``).
        box_names: the evaluation box's coordinates (``plan.target`` keys).
        method, family, order: the method's label, its kind (``Method.family``) and
            its place in tables (``Method.order``).
        n_iter: iterations the run's config asks for.
        projection: two box coordinates a trajectory figure draws by default
            (``System.default_projection``); box_low, box_high: the evaluation box.
        status: ``running``, ``complete``, ``interrupted``, ``failed`` or
            ``refused`` (a sweep's job whose settings were refused before it started);
            message: what stopped a run that did not complete.
        launches: what made the run, one entry per launch (a resumed run adds one):
            ``glx.provenance.this_launch``. Bit for bit, a record is reproduced on the
            machine and code that made it (docs/design.md).
    """

    system_name: str
    feature_names: list[str]
    feature_units: list[str]
    feature_labels: list[str]
    box_names: list[str]
    method: str
    family: str
    order: int
    n_iter: int
    projection: list[str] = field(default_factory=list)
    box_low: list[float] = field(default_factory=list)
    box_high: list[float] = field(default_factory=list)
    status: str = "running"
    message: str = ""
    launches: list[dict[str, Any]] = field(default_factory=list)

    @classmethod
    def of(cls, system: System, method: Any, system_name: str, n_iter: int,
           launches: list[dict[str, Any]] | None = None) -> RunDescription:
        """The description of a run of ``method`` on ``system`` (``launches``: the
        earlier launches' and this one's)."""
        return cls(launches=list(launches or []),
                   system_name=str(system_name), feature_names=list(system.feature_names),
                   feature_units=list(system.feature_units) or [""] * system.d_f,
                   feature_labels=list(system.feature_labels), box_names=list(system.box_names),
                   method=method.label, family=method.family, order=int(method.order),
                   n_iter=int(n_iter), projection=list(system.default_projection()),
                   box_low=system.box_low.tolist(), box_high=system.box_high.tolist())

    @classmethod
    def refused(cls, message: str) -> RunDescription:
        """The description of a sweep job refused before it started (nothing else known)."""
        return cls(system_name="", feature_names=[], feature_units=[], feature_labels=[],
                   box_names=[], method="", family="", order=0, n_iter=0, status="refused",
                   message=message)

    def ended(self, status: str, message: str = "") -> RunDescription:
        return dataclasses.replace(self, status=status, message=message)

    @property
    def units(self) -> dict[str, str]:
        return dict(zip(self.feature_names, self.feature_units, strict=True))

    @property
    def labels(self) -> dict[str, str]:
        return dict(zip(self.feature_names, self.feature_labels, strict=True))


class RunDir:
    """A run dir's files and how to read them (see the module docstring)."""

    def __init__(self, path: str | Path) -> None:
        self.path = Path(path)

    def __truediv__(self, name: str) -> Path:
        return self.path / name

    def __repr__(self) -> str:
        return f"RunDir({str(self.path)!r})"

    # ------------------------------------------------------------- writing
    def write_description(self, description: RunDescription) -> None:
        atomic_write(self / DESCRIPTION,
                     lambda fh: json.dump(dataclasses.asdict(description), fh, indent=1), "w")

    def write_config(self, cfg: DictConfig) -> None:
        from omegaconf import OmegaConf

        atomic_write(self / CONFIG, lambda fh: OmegaConf.save(cfg, fh, resolve=True), "w")

    # ------------------------------------------------------------- reading
    def description(self) -> RunDescription | None:
        """``run.json``, or ``None`` for a dir without one (a run that never started)."""
        path = self / DESCRIPTION
        if not path.is_file():
            return None
        return RunDescription(**json.loads(path.read_text()))

    def records(self) -> list[Record]:
        """The records of ``metrics.jsonl`` (none if there is no such file).

        Raises ``ValueError`` on a line cut short (a run killed mid-write).
        """
        path = self / METRICS
        if not path.is_file():
            return []
        with path.open() as fh:
            return [Record.from_json(json.loads(line)) for line in fh if line.strip()]

    def config(self) -> dict[str, Any]:
        """The run's config as a plain dict: glx's own resolved copy, else Hydra's."""
        if (self / CONFIG).is_file():
            # glx's copy is resolved plain YAML as ``write_config`` writes it (OmegaConf
            # quotes every string YAML 1.1 would read otherwise), which libyaml reads in
            # 0.6 ms against OmegaConf's 11 (median of 30, one reacher3 config); OmegaConf
            # had been 90 % of a board build over 1,800 runs (docs/performance.md). Both
            # read each of the 2,490 committed configs into the same dict.
            return yaml.load((self / CONFIG).read_text(),
                             Loader=getattr(yaml, "CSafeLoader", yaml.SafeLoader)) or {}
        if (self / HYDRA_CONFIG).is_file():
            from omegaconf import OmegaConf

            cfg = OmegaConf.load(self / HYDRA_CONFIG)
            try:
                return OmegaConf.to_container(cfg, resolve=True)
            except Exception:  # Hydra's copy may use resolvers only Hydra has
                return OmegaConf.to_container(cfg, resolve=False)
        return {}

    def n_iter(self) -> int:
        """Iterations the run's config asks for (0 if it has no config)."""
        return int(self.config().get("n_iter", 0))

    def complete_records(self) -> list[Record] | None:
        """The records of a complete run (``is_complete``), read once; ``None`` otherwise."""
        try:
            records = self.records()
        except ValueError:
            return None
        return records if reached_the_end(records, self.n_iter()) else None

    def is_complete(self) -> bool:
        """Whether ``metrics.jsonl`` holds the record of the last iteration asked for."""
        return self.complete_records() is not None

    def has_run(self) -> bool:
        """Whether the dir holds anything a run wrote (not only a refused launch's files)."""
        return self.path.is_dir() and any(p.name != HYDRA and p.suffix != ".log"
                                          for p in self.path.iterdir())

    def trajectories(self) -> Paths | None:
        """Where each iteration went (``paths.npz``; ``None`` for a run that wrote none)."""
        from glx.data import Paths

        return Paths.load(self / PATHS) if (self / PATHS).is_file() else None

    def remove_if_unused(self, up_to: Path | None = None) -> None:
        """Remove the dir if it holds nothing but Hydra's files (a refused launch's), and
        then each parent left empty, up to (not including) ``up_to``."""
        if not (self.path.is_dir() and not self.has_run()):
            return
        shutil.rmtree(self.path)
        if up_to is None:
            return
        top, parent = Path(up_to).resolve(), self.path.resolve().parent
        while parent != top and top in parent.parents and not any(parent.iterdir()):
            parent.rmdir()
            parent = parent.parent


def reached_the_end(records: list[Record], n_iter: int) -> bool:
    """Whether ``records`` hold the record of the last of ``n_iter`` iterations: the one
    test of a complete run (``RunDir.is_complete``, the report's jobs)."""
    return bool(records) and records[-1].iteration >= n_iter > 0


def is_complete(run_dir: str | Path) -> bool:
    """Whether the run in ``run_dir`` reached the last iteration its config asks for."""
    return RunDir(run_dir).is_complete()


# ----------------------------------------------------------------- checkpoint
def save_checkpoint(run_dir: RunDir, state: dict[str, Any]) -> None:
    """What a resumed run needs after an iteration (tensors and numbers only)."""
    import torch

    atomic_write(run_dir / CHECKPOINT, lambda fh: torch.save(state, fh))


def load_checkpoint(run_dir: RunDir) -> dict[str, Any]:
    """The dict written by ``save_checkpoint``; a clear error if it cannot be read."""
    import torch

    from glx.errors import UsageError

    path = run_dir / CHECKPOINT
    try:
        state = torch.load(path, weights_only=True)
        if not isinstance(state, dict) or "iteration" not in state:
            raise ValueError("not a glx checkpoint")
        return state
    except Exception as err:  # truncated, corrupt or foreign: refuse, never overwrite
        raise UsageError(f"{path} cannot be read ({type(err).__name__}: {err}); it was left "
                         "as it is: move it away and run with resume=false to start "
                         "this run dir afresh") from None


# -------------------------------------------------------------- reading runs
class LoadedRun(NamedTuple):
    """A finished (or interrupted) run, as ``glx.load_run`` returns it."""

    system: System
    model: DynamicsModel
    config: DictConfig


def load_run(run_dir: str | Path) -> LoadedRun:
    """The system, the last fitted model and the resolved config of a run dir.

    Example::

        system, model, cfg = glx.load_run("outputs/runs/<time>_iglob_cartpole_seed0")
        x, u = system.sample_states(5, gen), system.sample_actions(5, gen)
        mean, var = model.predict(system.features(x), u)  # next GP states
    """
    from hydra.utils import instantiate
    from omegaconf import OmegaConf

    from glx.models.base import DynamicsModel

    run = RunDir(run_dir)
    for name in (CONFIG, MODEL):
        if not (run / name).is_file():
            raise FileNotFoundError(f"{run.path} is not a finished glx run dir: no {name}")
    cfg = OmegaConf.load(run / CONFIG)
    return LoadedRun(instantiate(cfg.system), DynamicsModel.load(run / MODEL), cfg)


def hydra_output_dir() -> Path:
    """The run dir Hydra made for this job."""
    from hydra.core.hydra_config import HydraConfig

    return Path(HydraConfig.get().runtime.output_dir)
