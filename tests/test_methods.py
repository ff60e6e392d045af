"""Every method: exact action counts, bounds, targets in the box, informative targets."""

from __future__ import annotations

import pytest
import torch
from hydra.utils import instantiate

from glx.run import build
from glx.systems.base import System

METHODS = ["random", "sepa", "info", "glob", "iglob"]


def _fitted(small_cfg, method: str, *extra: str):
    cfg = small_cfg(f"method={method}", *extra)
    system, model, meth, _ = build(cfg)
    gen = torch.Generator().manual_seed(0)
    actions = system.sample_actions(int(cfg.rollout_length), gen)
    states = system.rollout(actions)
    f = system.features(states)
    model.fit(f[:-1], actions, f[1:])
    return cfg, system, model, meth, gen


def _inside_box(system: System, x: torch.Tensor) -> bool:
    q = system.to_box(x)
    return bool(((q >= system.box_low - 1e-9) & (q <= system.box_high + 1e-9)).all())


@pytest.mark.parametrize("method", METHODS)
def test_method_returns_the_per_iteration_actions_within_bounds(small_cfg, method):
    cfg, system, model, meth, gen = _fitted(small_cfg, method)
    proposal = meth.propose(model, system, gen)
    assert proposal.actions.shape == (int(cfg.rollout_length), system.d_u)
    assert meth.n_actions == int(cfg.rollout_length)
    assert bool((proposal.actions >= system.u_min).all())
    assert bool((proposal.actions <= system.u_max).all())
    if method in ("sepa", "glob", "iglob"):
        assert proposal.target is not None and _inside_box(system, proposal.target)
    assert all(isinstance(v, float | list) for v in proposal.info.values())
    for key, value in proposal.info.items():
        if key.endswith("/fvals"):
            assert len(value) == cfg.planner.restarts
            assert min(value) == pytest.approx(proposal.info[key[:-1]])


@pytest.mark.parametrize("method", ["glob", "iglob", "sepa"])
def test_targets_are_where_the_model_is_uncertain(small_cfg, method):
    """x* (eq. 12) and x̄0 (eq. 17) have higher predictive variance than x0."""
    _, system, model, meth, gen = _fitted(small_cfg, method, "planner.restarts=4",
                                          "planner.maxiter=60")
    proposal = meth.propose(model, system, gen)
    zero_u = torch.zeros(1, system.d_u, dtype=torch.float64)
    _, var_x0 = model.predict(system.features(system.x0)[None], zero_u)
    _, var_target = model.predict(system.features(proposal.target)[None], zero_u)
    assert float(var_target.log().sum()) > float(var_x0.log().sum()) + 1.0


def test_paper_horizons_are_consistent_for_every_method():
    """With the real conf, every method on the cart-pole executes 41 actions (Table 1)."""
    from conftest import compose_cfg
    for method in METHODS:
        cfg = compose_cfg([f"method={method}"], shrink=False)
        meth = instantiate(cfg.method, planner=instantiate(cfg.planner))
        assert meth.n_actions == 41 == cfg.rollout_length


def test_horizons_are_overridable(small_cfg):
    cfg = small_cfg("method=iglob", "method.M=6", "method.T=2")
    meth = instantiate(cfg.method, planner=instantiate(cfg.planner))
    assert (meth.M, meth.T) == (6, 2)
