"""``python -m glx``: compose the config and run one experiment (or a sweep's job)."""

from __future__ import annotations

import logging
import os
import shlex
import sys
from pathlib import Path

import hydra
from omegaconf import DictConfig, OmegaConf

os.environ.setdefault("MUJOCO_GL", "disable")


@hydra.main(version_base="1.3", config_path="pkg://glx.conf", config_name="config")
def main(cfg: DictConfig) -> None:
    from hydra.core.hydra_config import HydraConfig
    from hydra.types import RunMode

    from glx.errors import RunInterrupted, UsageError
    from glx.outputs import RunDescription, RunDir
    from glx.run import run

    hydra_cfg = HydraConfig.get()
    out = Path(hydra_cfg.runtime.output_dir)
    if OmegaConf.select(cfg, "system.task", default=None) == "list":  # system=dmc
        from glx.systems.dmc import supported_tasks

        RunDir(out).remove_if_unused()
        print("\n".join(supported_tasks()))
        return
    try:
        run(cfg, out)
    except UsageError as err:
        if hydra_cfg.mode == RunMode.MULTIRUN:
            # the job's run.json and log name the error (glx.report lists it); Hydra
            # reports the failed job after the others have run
            logging.getLogger("glx").error("glx: error: %s", err)
            if RunDir(out).description() is None:
                RunDir(out).write_description(RunDescription.refused(f"glx: error: {err}"))
            raise
        RunDir(out).remove_if_unused()  # a refused run leaves no run dir behind
        print(f"glx: error: {err}", file=sys.stderr)
        sys.exit(2)
    except RunInterrupted as err:
        print(f"glx: {err}; resume with: {resume_command(hydra_cfg.overrides.task, out)}",
              file=sys.stderr)
        sys.exit(err.exit_code)


def resume_command(overrides: list[str], out: Path) -> str:
    """The command line that continues the run in ``out`` with the same overrides."""
    keep = [o for o in overrides
            if o.split("=", 1)[0].lstrip("+~") not in ("resume", "hydra.run.dir")]
    args = [*keep, "resume=true", f"hydra.run.dir={out}"]
    return " ".join(["python -m glx", *(shlex.quote(a) for a in args)])


if __name__ == "__main__":
    main()
