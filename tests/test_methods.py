"""Every method: exact action counts, bounds, targets in the box, informative targets."""

from __future__ import annotations

import pytest
import torch
from hydra.utils import instantiate

from glx.build import build
from glx.methods.catalog import method_names
from glx.planning.base import Planner
from glx.systems.base import System

METHODS = method_names()  # every option of conf/method/
STEERING = ("sepa", "glob", "iglob")  # the methods that steer towards a target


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
    assert meth.rollout_length == int(cfg.rollout_length)
    assert bool((proposal.actions >= system.u_min).all())
    assert bool((proposal.actions <= system.u_max).all())
    if method in STEERING:
        assert proposal.target is not None
    if proposal.target is not None:
        assert _inside_box(system, proposal.target)
    assert all(isinstance(v, float | list) for v in proposal.info.values())
    for key, value in proposal.info.items():
        if key.endswith("/fvals"):  # steering is a sum of squares: the LM solver's starts
            starts = cfg.planner.lm_restarts if key == "steer/fvals" else cfg.planner.restarts
            assert len(value) == starts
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
        meth = instantiate(cfg.method)
        assert meth.rollout_length == 41 == cfg.rollout_length


def test_horizons_are_overridable_and_the_other_follows(small_cfg):
    """Either horizon may be set (rollout_length = 12 here); the other follows, and both
    may be set where they add up."""
    for overrides, expected in [(["method.M=6"], (6, 6)), (["method.T=2"], (10, 2)),
                                (["method.M=7", "method.T=5"], (7, 5))]:
        meth = instantiate(small_cfg("method=iglob", *overrides).method)
        assert (meth.M, meth.T, meth.rollout_length) == (*expected, 12), overrides
    glob = instantiate(small_cfg("method=glob", "method.T=4").method)
    assert (glob.M, glob.T) == (7, 4)  # Glob executes u* besides: 7 + 1 + 4


class _RecordingPlanner(Planner):
    """Returns a fixed random point of the box and records every problem it was given
    (a sum of squares through the base class's ``minimize_squares``: its cost)."""

    def __init__(self):
        self.calls = []

    def minimize(self, objective, lower, upper, generator, initial=None):
        from glx.planning.base import PlanResult
        x = lower + (upper - lower) * torch.rand(lower.numel(), generator=generator,
                                                 dtype=torch.float64)
        self.calls.append((objective, x))
        fval = float(objective(x[None])[0])
        return PlanResult(x=x, fval=fval, fvals=torch.tensor([fval]),
                          iterations=torch.tensor([0]), converged=torch.tensor([True]),
                          runtime=0.0)


def test_sepa_and_glob_apply_u_star_after_steering_and_glob_explores_from_x_m1(small_cfg):
    from glx.methods import Glob, Sepa
    from glx.planning import trajectory_entropy
    _, system, model, _, gen = _fitted(small_cfg, "random")
    nb = len(system.box_names)
    for cls, kwargs in ((Sepa, {}), (Glob, {"T": 3})):
        planner = _RecordingPlanner()
        method = cls(rollout_length=8, planner=planner, **kwargs)
        proposal = method.propose(model, system, gen)
        (_, point), (_, steer) = planner.calls[:2]
        u_star = point[nb:]
        M = method.M
        assert M == (7 if cls is Sepa else 4)  # 8 - 1, and 8 - 1 - 3
        torch.testing.assert_close(proposal.actions[:M], steer.reshape(M, -1))
        torch.testing.assert_close(proposal.actions[M], u_star)
        torch.testing.assert_close(proposal.target, system.from_box(point[:nb]))
        if cls is Glob:
            local_objective, local = planner.calls[2]
            torch.testing.assert_close(proposal.actions[M + 1:], local.reshape(3, -1))
            states, _ = model.mean_rollout(system.features(system.x0)[None],
                                           proposal.actions[None, :M + 1])
            expected = -trajectory_entropy(model, states[:, -1], local.reshape(1, 3, -1))
            torch.testing.assert_close(local_objective(local[None]), expected)


def test_iglob_steers_to_the_start_of_its_informative_trajectory(small_cfg):
    from glx.methods import IGlob
    from glx.planning import reach_cost
    _, system, model, _, gen = _fitted(small_cfg, "random")
    nb = len(system.box_names)
    planner = _RecordingPlanner()
    method = IGlob(rollout_length=8, planner=planner, M=5)
    proposal = method.propose(model, system, gen)
    (_, traj), (steer_objective, steer) = planner.calls
    x_bar = system.from_box(traj[:nb])
    torch.testing.assert_close(proposal.target, x_bar)
    torch.testing.assert_close(proposal.actions[:5], steer.reshape(5, -1))
    torch.testing.assert_close(proposal.actions[5:], traj[nb:].reshape(3, -1))
    q, r, qf = method.weights(system, model)
    expected = reach_cost(model, system.features(system.x0)[None], steer.reshape(1, 5, -1),
                          system.features(x_bar), q, r, qf)
    torch.testing.assert_close(steer_objective(steer[None]), expected)
