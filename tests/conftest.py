"""Shared fixtures: configs composed from the real ``conf/``, shrunk for speed."""

from __future__ import annotations

import os
from pathlib import Path

import pytest
import torch
from hydra import compose, initialize_config_dir
from omegaconf import DictConfig

import glx  # noqa: F401  (registers the typed config schema)

os.environ.setdefault("MUJOCO_GL", "disable")
torch.set_num_threads(1)  # glx's run default: the GP matrices are too small to thread
CONF = Path(__file__).resolve().parents[1] / "conf"

# A loop small enough for a test: 8 actions per iteration, every method's
# horizons summing to that, tiny evaluation sets and a short planner.
SHRINK = [
    "n_iter=2", "rollout_length=8",
    "horizons.sepa.M=7", "horizons.info.T=8", "horizons.glob.M=4", "horizons.glob.T=3",
    "horizons.iglob.M=5", "horizons.iglob.T=3",
    "evaluation.n_onestep=64", "evaluation.longterm_steps=3", "evaluation.n_trajectories=2",
    "evaluation.trajectory_length=10", "evaluation.starts_per_trajectory=3",
    "planner.restarts=2", "planner.maxiter=15", "model.fit_maxiter=60", "progress=false",
]


def compose_cfg(overrides: list[str] = (), shrink: bool = True) -> DictConfig:
    with initialize_config_dir(version_base="1.3", config_dir=str(CONF)):
        return compose(config_name="config",
                       overrides=(SHRINK if shrink else []) + list(overrides))


@pytest.fixture
def small_cfg():
    """``small_cfg(*overrides)`` -> a shrunk, composed config."""
    def make(*overrides: str) -> DictConfig:
        return compose_cfg(list(overrides))
    return make
