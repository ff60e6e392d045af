"""The configs against values typed from the paper (Tang et al. 2022, §IV, Table 1, §V).

Each number below was copied from the paper's text, not from glx's configs: a
config edited away from the paper fails here.
"""

from __future__ import annotations

import math

import pytest
import torch
from conftest import compose_cfg
from hydra.utils import instantiate

from glx.build import build

PI = math.pi
# Table 1: horizons per method and system
TABLE_1 = {
    "cartpole": {"sepa": {"M": 40}, "info": {"T": 41}, "glob": {"M": 30, "T": 10},
                 "iglob": {"M": 31, "T": 10}},
    "reacher2": {"sepa": {"M": 60}, "info": {"T": 61}, "glob": {"M": 50, "T": 10},
                 "iglob": {"M": 51, "T": 10}},
    "reacher3": {"sepa": {"M": 60}, "info": {"T": 61}, "glob": {"M": 50, "T": 10},
                 "iglob": {"M": 51, "T": 10}},
}
# §V: N_iter; §IV.B: N1 one-step samples, K long-term steps, N2 test trajectories
PAPER = {
    "cartpole": {"n_iter": 4, "N1": 1250, "K": 10, "N2": 6, "u": (-3.5, 3.5), "dt": 0.1,
                 "x0": [0, 0, 0, 0],
                 "box": {"y": (-20, 20), "ydot": (-10, 10), "theta": (-PI, PI),
                         "thetadot": (-10, 10)},
                 "grid": {"ydot": 10, "theta": 20, "thetadot": 10}},
    "reacher2": {"n_iter": 6, "N1": 1250, "K": 20, "N2": 6, "u": (-0.2, 0.2), "dt": 0.01,
                 "x0": [1, 1, 0, 0, 0, 0],
                 "box": {"joint0": (-PI, PI), "joint1": (-PI, PI), "vx": (-15, 15),
                         "vy": (-15, 15)},
                 "grid": {"joint0": 20, "joint1": 20, "vx": 10, "vy": 10}},
    "reacher3": {"n_iter": 7, "N1": 5000, "K": 20, "N2": 8, "u": (-0.2, 0.2), "dt": 0.01,
                 "x0": [1, 1, 1, 0, 0, 0, 0, 0, 0],
                 "box": {"joint0": (-PI, PI), "joint1": (-PI, PI), "joint2": (-PI, PI),
                         "joint0_dot": (-10, 10), "joint1_dot": (-10, 10),
                         "joint2_dot": (-10, 10)},
                 "grid": {"joint0": 20, "joint1": 20, "joint2": 20, "joint0_dot": 10,
                          "joint1_dot": 10, "joint2_dot": 10}},
}


@pytest.mark.parametrize("system", sorted(TABLE_1))
@pytest.mark.parametrize("method", ["sepa", "info", "glob", "iglob"])
def test_table_1_horizons(system, method):
    """The defaults derive Table 1's horizons from each system's rollout length alone."""
    cfg = compose_cfg([f"system={system}", f"method={method}"], shrink=False)
    built = instantiate(cfg.method)
    for key, value in TABLE_1[system][method].items():
        assert getattr(built, key) == value, (system, method, key)
    assert built.resolved_settings() == TABLE_1[system][method]
    # every method collects the same number of samples per iteration (§IV.A)
    per_iteration = 41 if system == "cartpole" else 61
    assert cfg.rollout_length == built.rollout_length == per_iteration
    assert instantiate(compose_cfg([f"system={system}", "method=random"],
                                   shrink=False).method).rollout_length == per_iteration


@pytest.mark.parametrize("name", sorted(PAPER))
def test_system_and_evaluation_settings(name):
    paper = PAPER[name]
    cfg = compose_cfg([f"system={name}"], shrink=False)
    assert cfg.n_iter == paper["n_iter"]
    assert cfg.evaluation.n_onestep == paper["N1"]
    assert cfg.evaluation.longterm_steps == paper["K"]
    assert cfg.evaluation.n_trajectories == paper["N2"]
    system, _, _, evaluator = build(cfg)
    assert system.dt == pytest.approx(paper["dt"])
    assert system.u_min.tolist() == [paper["u"][0]] * system.d_u
    assert system.u_max.tolist() == [paper["u"][1]] * system.d_u
    assert system.x0.tolist() == pytest.approx(paper["x0"])
    assert list(system.box_names) == list(paper["box"])
    for i, (lo, hi) in enumerate(paper["box"].values()):
        assert float(system.box_low[i]) == pytest.approx(lo)
        assert float(system.box_high[i]) == pytest.approx(hi)
    assert dict(zip(system.grid_dims, system.grid_bins, strict=True)) == paper["grid"]
    assert evaluator.onestep_f.shape[0] == paper["N1"]


def test_cartpole_physical_parameters():
    """§IV.A.1: m1 = m2 = 0.5 kg, l = 0.6 m, friction 0.2 N s/m, u in [-3.5, 3.5] N."""
    cfg = compose_cfg(["system=cartpole"], shrink=False)
    system = build(cfg).system
    assert (system.m1, system.m2, system.l, system.b) == (0.5, 0.5, 0.6, 0.2)
    assert system.dt == 0.1
    assert torch.equal(system.x0, torch.zeros(4, dtype=torch.float64))
    # θ is measured from hanging down: x0 (θ = 0) is the stable equilibrium
    assert system.state_names == ("y", "ydot", "theta", "thetadot")
    # the GP state extends θ to (sin θ, cos θ) (§IV.A)
    assert system.feature_names == ("y", "ydot", "sin_theta", "cos_theta", "thetadot")
