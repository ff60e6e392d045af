"""``python -m glx``: compose the config and run one experiment (or a sweep's job)."""

from __future__ import annotations

import os

import hydra
from omegaconf import DictConfig

os.environ.setdefault("MUJOCO_GL", "disable")


@hydra.main(version_base="1.3", config_path="pkg://glx.conf", config_name="config")
def main(cfg: DictConfig) -> None:
    from glx.run import run

    run(cfg)


if __name__ == "__main__":
    main()
