"""Shared fixtures: configs composed from the real ``conf/``, shrunk for speed."""

from __future__ import annotations

import json
import os
from pathlib import Path

import pytest
import torch
from hydra import compose, initialize_config_dir
from omegaconf import DictConfig

import glx  # noqa: F401  (registers the typed config schema)

os.environ.setdefault("MUJOCO_GL", "disable")
# glx's run default: the GP matrices are too small to thread. CI runs the numerical tests
# a second time with GLX_TEST_THREADS=2, so that a comparison which only holds for one
# summation order fails there (multithreaded reductions and BLAS calls sum in other orders)
torch.set_num_threads(int(os.environ.get("GLX_TEST_THREADS", "1")))
CONF = Path(__file__).resolve().parents[1] / "conf"

# A loop small enough for a test: 12 actions per iteration (every method derives its
# horizons from it: the global-local methods keep the paper's T = 10 and steer for the
# rest), tiny evaluation sets and a short planner.
ROLLOUT = 12
SHRINK = [
    "n_iter=2", f"rollout_length={ROLLOUT}",
    "evaluation.n_onestep=64", "evaluation.longterm_steps=3", "evaluation.n_trajectories=2",
    "evaluation.trajectory_length=10", "evaluation.starts_per_trajectory=3",
    "planner.restarts=2", "planner.maxiter=15", "planner.lm_restarts=2", "planner.lm_maxiter=15",
    "model.fit_maxiter=60", "progress=false",
]


def compose_cfg(overrides: list[str] = (), shrink: bool = True) -> DictConfig:
    """The config of ``python -m glx <overrides>``; with ``shrink``, sized for a test."""
    with initialize_config_dir(version_base="1.3", config_dir=str(CONF)):
        return compose(config_name="config",
                       overrides=(SHRINK if shrink else []) + list(overrides))


@pytest.fixture
def small_cfg():
    """``small_cfg(*overrides)`` -> a shrunk, composed config."""
    def make(*overrides: str) -> DictConfig:
        return compose_cfg(list(overrides))
    return make


def read_metrics(path) -> list[dict]:
    """The raw JSON objects of a ``metrics.jsonl`` (what the file holds, as a reader sees it)."""
    with Path(path).open() as fh:
        return [json.loads(line) for line in fh if line.strip()]


def random_rollout(system, n: int, seed: int):
    """One rollout of ``n`` random actions from x0 (generator seeded with ``seed``):
    ``(actions n x d_u, GP states n+1 x d_f)``, the tests' usual training data."""
    import torch

    actions = system.sample_actions(n, torch.Generator().manual_seed(seed))
    return actions, system.features(system.rollout(actions))
