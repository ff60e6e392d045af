"""``python -m glx``: compose the config and run one experiment (or a sweep's job).

Before Hydra starts, the command line is read once more, so that every mistake is
one line (``glx: error: ...``, exit status 2) and leaves nothing behind:

* ``system.task=list`` prints the dm_control tasks glx can run, without a run dir;
* ``resume=<run dir>`` continues that run with its own launch's overrides (and any
  given beside it, e.g. a larger ``n_iter``);
* the overrides are composed (each value of a sweep too) and a composition error —
  an unknown option, an unknown key, a value of the wrong type — is reported as one
  line naming the override and what is allowed, before Hydra makes any dir.

The task function returns the final record's ``objective`` (default the one-step
score), which Hydra's sweepers (``hydra/sweeper=optuna``) minimise.
"""

from __future__ import annotations

import logging
import os
import shlex
import sys
from pathlib import Path

import hydra
from omegaconf import DictConfig

from glx.config import PRIMARY

os.environ.setdefault("MUJOCO_GL", "disable")


@hydra.main(version_base="1.3", config_path="pkg://glx.conf", config_name=PRIMARY)
def main(cfg: DictConfig) -> float | None:
    from hydra.core.hydra_config import HydraConfig
    from hydra.types import RunMode

    from glx.errors import RunInterrupted, UsageError
    from glx.outputs import RunDescription, RunDir
    from glx.run import run

    hydra_cfg = HydraConfig.get()
    out = Path(hydra_cfg.runtime.output_dir)
    try:
        records = run(cfg, out)
    except UsageError as err:
        if hydra_cfg.mode == RunMode.MULTIRUN:
            # the job's run.json and log name the error (glx.report lists it); Hydra
            # reports the failed job after the others have run
            logging.getLogger("glx").error("glx: error: %s", err)
            if RunDir(out).description() is None:
                RunDir(out).write_description(RunDescription.refused(f"glx: error: {err}"))
            raise
        RunDir(out).remove_if_unused(up_to=Path.cwd())  # a refused run leaves nothing behind
        print(f"glx: error: {err}", file=sys.stderr)
        sys.exit(2)
    except RunInterrupted as err:
        print(f"glx: {err}; resume with: {resume_command(hydra_cfg.overrides.task, out)}",
              file=sys.stderr)
        sys.exit(err.exit_code)
    return float(getattr(records[-1], cfg.get("objective", "onestep_score"))) if records else None


def resume_command(overrides: list[str], out: Path) -> str:
    """The command line that continues the run in ``out`` with the same overrides."""
    keep = [o for o in overrides
            if o.split("=", 1)[0].lstrip("+~") not in ("resume", "hydra.run.dir")]
    args = [*keep, "resume=true", f"hydra.run.dir={out}"]
    return " ".join(["python -m glx", *(shlex.quote(a) for a in args)])


def cli(argv: list[str]) -> None:
    """The command line: the checks of the module docstring, then Hydra's ``main``."""
    from glx.cli import CliError, check_overrides, resume_args

    try:
        if "system.task=list" in argv:
            from glx.systems.dmc import supported_tasks

            print("\n".join(supported_tasks()))
            return
        argv = resume_args(argv)
        check_overrides(argv)
    except CliError as err:
        print(f"glx: error: {err}", file=sys.stderr)
        sys.exit(2)
    sys.argv = [sys.argv[0], *argv]
    main()


if __name__ == "__main__":
    cli(sys.argv[1:])
