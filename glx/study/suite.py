"""A benchmark suite: tasks × methods × seeds, read from a YAML file (``glx/study/suites/``).

A suite names its **tasks** (each the glx overrides that make it, its seeds and why it is
in the suite) and its **entries** (a ``conf/method/`` option, or ``<method>+<setting>``
with one of the study's settings, ``glx.study.runs.SETTINGS``). Every value can be changed
by a dotted ``key=value`` (OmegaConf's dot-list: ``seeds=5``, ``tasks.pendulum.seeds=3``,
``methods=[random,sepa]``), and every mistake is a one-line ``ValueError`` before any run
starts: an unknown task, method or setting, seeds that are not a count or a range, a
task whose overrides do not compose with an entry's or whose system cannot be built
(``check_task``), a suite without ``random`` (the leaderboard's denominator).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import yaml
from omegaconf import DictConfig, ListConfig, OmegaConf
from omegaconf.errors import OmegaConfBaseException

from glx.study.runs import SETTINGS, run_name, runs_dir

#: the suites that come with glx (``--suite <name>``)
SUITES = Path(__file__).resolve().parent / "suites"
#: the entry every leaderboard divides by
BASELINE = "random"


@dataclass(frozen=True)
class Task:
    """One task of a suite: ``python -m glx`` with ``overrides``, on ``seeds``."""

    name: str
    overrides: tuple[str, ...]
    seeds: tuple[int, ...]
    why: str = ""


@dataclass(frozen=True)
class Entry:
    """One row of a leaderboard: a method, with one of the study's settings or none."""

    name: str  # "sepa" or "sepa+closed"
    method: str
    setting: str | None = None

    @classmethod
    def parse(cls, name: str) -> Entry:
        method, _, setting = str(name).partition("+")
        return cls(str(name), method, setting or None)

    @property
    def overrides(self) -> list[str]:
        """The glx overrides of this entry (its method and its setting's)."""
        return [f"method={self.method}", *([SETTINGS[self.setting]] if self.setting else [])]

    def runs(self, results: Path, task: Task) -> Path:
        """The dir of this entry's run dirs on ``task``."""
        return runs_dir(results, task.name, self.setting)

    def run_dir(self, results: Path, task: Task, seed: int) -> Path:
        return self.runs(results, task) / run_name(self.method, seed)


@dataclass(frozen=True)
class Suite:
    """A suite's tasks and entries (the YAML it came from in ``config``)."""

    name: str
    tasks: tuple[Task, ...]
    entries: tuple[Entry, ...]
    config: DictConfig

    def task(self, name: str) -> Task:
        """The task called ``name`` (a ``KeyError`` naming it where there is none)."""
        for task in self.tasks:
            if task.name == name:
                return task
        raise KeyError(name)

    def yaml(self) -> str:
        """The suite's settings after every override (``--cfg``)."""
        return OmegaConf.to_yaml(self.config)


def suite_path(suite: str | Path) -> Path:
    """A suite's YAML: a path, or the name of one in ``glx/study/suites/``."""
    path = Path(suite)
    if path.suffix in (".yaml", ".yml") and path.is_file():
        return path
    named = SUITES / f"{suite}.yaml"
    if named.is_file():
        return named
    known = ", ".join(sorted(p.stem for p in SUITES.glob("*.yaml")))
    raise ValueError(f"suite {str(suite)!r}: no such suite file; give a .yaml path or one "
                     f"of {known}")


def _seeds(value: object, where: str) -> tuple[int, ...]:
    """A count ``n`` (seeds 0..n-1) or a range ``"a-b"`` / list ``"a,b,c"``."""
    from glx.study.sweep import parse_seeds

    if isinstance(value, int) and not isinstance(value, bool) and value >= 1:
        return tuple(range(value))
    if isinstance(value, str):
        try:
            return tuple(parse_seeds(value))
        except ValueError:
            pass
    raise ValueError(f"{where}: seeds must be a count >= 1, a range a-b or a list a,b,c, "
                     f"got {value!r}")


def check_task(task: Task, entries: Sequence[Entry]) -> None:
    """Compose the task with every entry, build its system and evaluation sets once and
    every entry's model and method for it (horizons, closed-loop execution), so that a
    mistake in a task or an entry is a one-line ``ValueError`` before any run rather than
    a failed run hours in."""
    from glx.api import check_variants
    from glx.cli import CliError, check_overrides
    from glx.errors import UsageError

    try:
        check_variants([*task.overrides, f"method={BASELINE}"], [e.overrides for e in entries])
    except UsageError as err:
        raise ValueError(f"tasks.{task.name}: {err}") from None
    except Exception:  # Hydra's, for an override that does not compose: say which in one line
        try:
            for entry in entries:
                check_overrides([*task.overrides, *entry.overrides])
        except CliError as err:
            raise ValueError(f"tasks.{task.name}: {err}") from None
        raise


def load_suite(suite: str | Path = "default", sets: Sequence[str] = (),
               tasks: Sequence[str] | None = None, methods: Sequence[str] | None = None,
               check: bool = True) -> Suite:
    """The suite after the dotted overrides ``sets``, cut to ``tasks`` and ``methods``.

    Args:
        check: ``check_task`` every task (off for reading a finished benchmark's runs or
            printing its settings).
    """
    from glx.methods.catalog import method_names

    path = suite_path(suite)
    try:
        cfg = OmegaConf.merge(OmegaConf.load(path), OmegaConf.from_dotlist(list(sets)))
    except (OmegaConfBaseException, yaml.YAMLError) as err:
        raise ValueError(f"suite {path.name}: {str(err).splitlines()[0]}") from None
    if not isinstance(cfg.get("tasks"), DictConfig) or not cfg.tasks:
        raise ValueError(f"suite {path.name}: no tasks (a mapping name: {{overrides, ...}})")
    if not isinstance(cfg.get("methods"), ListConfig) or not cfg.methods:
        raise ValueError(f"suite {path.name}: methods must be a list of methods")
    for name in tasks or ():
        if name not in cfg.tasks:
            raise ValueError(f"task {name!r}: not in suite {path.name}; one of "
                             f"{', '.join(cfg.tasks)}")
    default_seeds = cfg.get("seeds", 10)
    picked = []
    for name, spec in cfg.tasks.items():
        if tasks and name not in tasks:
            continue
        where = f"tasks.{name}"
        overrides = spec.get("overrides") if isinstance(spec, DictConfig) else None
        if not isinstance(overrides, ListConfig) or not all(isinstance(o, str) and "=" in o
                                                            for o in overrides):
            raise ValueError(f"{where}.overrides must be a list of key=value overrides, got "
                             f"{OmegaConf.to_container(overrides) if overrides else overrides!r}")
        if any(o.split("=", 1)[0].lstrip("+~") in ("method", "seed") for o in overrides):
            raise ValueError(f"{where}.overrides: a task sets no method or seed (the suite's "
                             "methods and seeds do)")
        picked.append(Task(str(name), tuple(overrides),
                           _seeds(spec.get("seeds", default_seeds), where),
                           " ".join(str(spec.get("why", "")).split())))
    known = method_names()
    entries = []
    for name in (methods if methods is not None else cfg.methods):
        entry = Entry.parse(name)
        if entry.method not in known:
            raise ValueError(f"method {name!r}: no such method; one of {', '.join(known)} "
                             f"(with +<setting>: {', '.join(SETTINGS)})")
        if entry.setting is not None and entry.setting not in SETTINGS:
            raise ValueError(f"method {name!r}: no such setting {entry.setting!r}; one of "
                             f"{', '.join(SETTINGS)}")
        entries.append(entry)
    if BASELINE not in [e.name for e in entries]:
        raise ValueError(f"methods must include {BASELINE!r}: every leaderboard number is "
                         "an error divided by random actions' error")
    if check:
        for task in picked:
            check_task(task, entries)
    return Suite(path.stem, tuple(picked), tuple(entries), cfg)
