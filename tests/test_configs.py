"""The config tree: every option of every group composes and instantiates; bad input fails early."""

from __future__ import annotations

from pathlib import Path

import pytest
from conftest import CONF, compose_cfg
from hydra.errors import ConfigCompositionException, MissingConfigException
from hydra.utils import instantiate

from glx.build import build
from glx.run import run

GROUPS = {g: sorted(p.stem for p in (CONF / g).glob("*.yaml"))
          for g in ("system", "model", "method", "planner")}


def test_groups_are_populated():
    assert set(GROUPS["method"]) >= {"random", "sepa", "info", "glob", "iglob"}
    assert "cartpole" in GROUPS["system"]


@pytest.mark.parametrize("group, option", [(g, o) for g, opts in GROUPS.items() for o in opts])
def test_every_option_composes_and_builds(group, option, tmp_path):
    overrides = [f"{group}={option}"]
    if option == "mjcf":
        from test_mujoco import write_pendulum
        overrides.append(f"system.xml_path={write_pendulum(tmp_path)}")
    if option == "dmc":
        overrides.append("system.task=pendulum/swingup")
    cfg = compose_cfg(overrides, shrink=False)
    system, model, method, evaluator = build(cfg)
    assert method.rollout_length == cfg.rollout_length
    assert evaluator.onestep_f.shape == (cfg.evaluation.n_onestep, system.d_f)
    assert evaluator.longterm_u.shape == (
        cfg.evaluation.n_trajectories * cfg.evaluation.starts_per_trajectory,
        cfg.evaluation.longterm_steps, system.d_u)


def test_default_is_iglob_on_cartpole():
    cfg = compose_cfg([], shrink=False)
    assert cfg.method._target_ == "glx.methods.IGlob"
    assert cfg.system._target_ == "glx.systems.CartPole"
    assert (cfg.n_iter, cfg.rollout_length) == (4, 41)


@pytest.mark.parametrize("override", ["method=nope", "system=nope"])
def test_unknown_option_names_the_value(override):
    with pytest.raises(MissingConfigException, match="nope"):
        compose_cfg([override])


@pytest.mark.parametrize("override, match", [
    ("n_iter=0", "n_iter must be a positive integer, got 0"),
    ("rollout_length=-3", "rollout_length must be a positive integer, got -3"),
    ("method.M=0", "method.M must be an integer >= 1, got 0"),
    ("method.M=many", "method.M must be an integer >= 1, got 'many'"),
    ("method.M=2.5", "method.M must be an integer >= 1, got 2.5"),
    ("method.T=20", r"method.M = rollout_length - T = 12 - 20 = -8 must be >= 1"),
    ("method.M=30", r"method.T = rollout_length - M = 12 - 30 = -18 must be >= 1"),
    ("system.u_max=-1.0", "u_min < u_max"),
    ("planner.restarts=0", "planner.restarts"),
    ("model.target=bogus", "model.target must be one of"),
])
def test_bad_values_fail_before_any_work(override, match, tmp_path: Path):
    cfg = compose_cfg([override])
    with pytest.raises(ValueError, match=match):
        run(cfg, output_dir=tmp_path)
    assert not (tmp_path / "metrics.jsonl").exists()


def test_planner_instantiates_from_its_group():
    cfg = compose_cfg([], shrink=False)
    planner = instantiate(cfg.planner)
    assert planner.restarts == cfg.planner.restarts


@pytest.mark.parametrize("override", ["seed=abc", "n_iter=1.5",
                                      "evaluation.n_onestep=lots"])
def test_wrong_types_fail_at_composition(override):
    with pytest.raises(ConfigCompositionException, match=override.split("=")[0]):
        compose_cfg([override])


def test_typo_in_a_key_fails_at_composition():
    with pytest.raises(ConfigCompositionException, match="n_iters"):
        compose_cfg(["n_iters=3"])
