"""The command line's own checks, before Hydra runs: one line for every mistake.

Hydra reports a composition error (an unknown option, an unknown key, a value of
the wrong type) as a multi-line message with exit status 1, and a refused sweep
leaves its sweep dir behind; glx composes the overrides itself first and reports
such an error as one line naming the override and what is allowed.
"""

from __future__ import annotations

import difflib
import re
from pathlib import Path

from glx.config import PRIMARY
from glx.outputs import HYDRA_OVERRIDES

#: flags after which Hydra prints or inspects instead of running: nothing to check
INSPECTING = ("--help", "-h", "--hydra-help", "--cfg", "-c", "--info", "-i", "--version",
              "--shell-completion", "-sc", "--resolve")
#: command-line arguments that take the next argument as their value
WITH_VALUE = ("--config-path", "-cp", "--config-name", "-cn", "--config-dir", "-cd",
              "--experimental-rerun", "--package", "-p", "--cfg", "-c", "--info", "-i")


class CliError(Exception):
    """A command-line mistake, reported as ``glx: error: <message>`` with exit status 2."""


def _overrides(argv: list[str]) -> list[str]:
    out, skip = [], False
    for arg in argv:
        if skip:
            skip = False
        elif arg in WITH_VALUE:
            skip = True
        elif not arg.startswith("-"):
            out.append(arg)
    return out


def resume_args(argv: list[str]) -> list[str]:
    """``resume=<run dir>`` as that run's own launch overrides (``.hydra/overrides.yaml``)
    plus the other arguments given, ``resume=true`` and ``hydra.run.dir=<run dir>``."""
    from omegaconf import OmegaConf

    from glx.resuming import RESUME_MODES

    found = [a for a in argv if a.startswith("resume=")
             and a.split("=", 1)[1].lower() not in RESUME_MODES]
    if not found:
        return argv
    value = found[-1].split("=", 1)[1]
    run_dir = Path(value).expanduser()
    if not run_dir.is_dir():
        raise CliError(f"resume must be true, false, auto or a run dir, got {value!r}")
    saved = run_dir / HYDRA_OVERRIDES
    if not saved.is_file():
        raise CliError(f"resume={run_dir}: no {saved.relative_to(run_dir)} there; give a run "
                       "dir made by python -m glx (from Python: glx.resume(run_dir))")
    given = {o.split("=", 1)[0].lstrip("+~") for o in _overrides(argv)}
    kept = [o for o in OmegaConf.load(saved)
            if o.split("=", 1)[0].lstrip("+~") not in {*given, "resume", "hydra.run.dir"}]
    rest = [a for a in argv if a not in found]
    return [*kept, *rest, "resume=true", f"hydra.run.dir={run_dir}"]


def check_overrides(argv: list[str]) -> None:
    """Compose the config for every value of every sweep; a ``CliError`` on failure."""
    if any(a in INSPECTING or a.startswith("--cfg=") for a in argv):
        return
    from hydra import compose, initialize_config_module
    from hydra.core.override_parser.overrides_parser import OverridesParser
    from hydra.errors import HydraException

    if any(a in ("--config-path", "-cp", "--config-name", "-cn") or
           a.startswith(("--config-path=", "--config-name=")) for a in argv):
        return  # another primary config: Hydra itself reports what is wrong with it
    # Hydra's own settings are not composed here, except where configs are searched for
    ours = [o for o in _overrides(argv) if not o.lstrip("+~").startswith("hydra")
            or o.lstrip("+~").startswith("hydra.searchpath=")]
    ours += [f"hydra.searchpath=[file://{Path(d).resolve()}]" for d in _config_dirs(argv)]
    try:
        parsed = OverridesParser.create().parse_overrides(ours)
    except HydraException as err:
        raise CliError(str(err).splitlines()[0]) from None
    fixed = [o.input_line for o in parsed if not o.is_sweep_override()]
    sweeps = [(o.key_or_group, _values(o)) for o in parsed if o.is_sweep_override()]
    first = [f"{k}={v[0]}" for k, v in sweeps]
    trials = [fixed + first] + [fixed + first[:i] + [f"{k}={v}"] + first[i + 1:]
                                for i, (k, values) in enumerate(sweeps) for v in values[1:]]
    with initialize_config_module(config_module="glx.conf", version_base="1.3"):
        for overrides in trials:
            try:
                compose(config_name=PRIMARY, overrides=overrides)
            except Exception as err:  # Hydra's and OmegaConf's composition errors
                raise CliError(_one_line(err, overrides, compose)) from None


def _config_dirs(argv: list[str]) -> list[str]:
    """The folders given by ``--config-dir``/``-cd`` (searched as Hydra searches them)."""
    dirs = [b for a, b in zip(argv, argv[1:], strict=False) if a in ("--config-dir", "-cd")]
    return dirs + [a.split("=", 1)[1] for a in argv if a.startswith("--config-dir=")]


def _values(override) -> list[str]:
    values = list(override.sweep_string_iterator())
    if override.value().__class__.__name__ == "RangeSweep" and len(values) > 2:
        return [values[0], values[-1]]  # a range of integers: its ends stand for it
    return values


def _one_line(err: Exception, overrides: list[str], compose) -> str:
    """A composition error as one line naming the override and what is allowed."""
    text, cause = str(err), str(err.__cause__ or "")
    missing = re.search(r"Could not find '([^']+)'", text)
    if missing:
        group, _, option = missing.group(1).rpartition("/")
        options = re.findall(r"^\t(\S+)$", text.split("Config search path")[0], re.M)
        return (f"{group}={option}: no such option; {group} is one of {', '.join(options)}"
                if group else f"{option}: no such config")
    unknown = re.search(r"Could not override '([^']+)'", text)
    if unknown and "not in" in cause:
        key = unknown.group(1)
        others = [o for o in overrides if o.lstrip("+~").split("=", 1)[0] != key]
        hint = _did_you_mean(key, compose(config_name=PRIMARY, overrides=others))
        return f"{key}: no such setting{hint} (+{key}=... adds a new key)"
    detail = (cause or text).splitlines()[0]
    key = re.search(r"full_key: (\S+)", cause)
    shown = next((o for o in overrides if key and o.lstrip("+~").split("=")[0] == key.group(1)),
                 None)
    return f"{shown or (key.group(1) if key else 'overrides')}: {detail}"


def _did_you_mean(key: str, cfg) -> str:
    """The closest existing key beside ``key`` in ``cfg`` (composed from the other overrides)."""
    from omegaconf import OmegaConf

    parent, _, leaf = key.rpartition(".")
    node = OmegaConf.select(cfg, parent) if parent else cfg
    names = list(node.keys()) if hasattr(node, "keys") else []
    close = difflib.get_close_matches(leaf, [str(n) for n in names], n=1)
    return f" (did you mean {(parent + '.') if parent else ''}{close[0]}?)" if close else ""
