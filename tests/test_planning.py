"""The planner on problems with known optima; objective gradients vs finite differences."""

from __future__ import annotations

import pytest
import torch
from tolerances import ulps

from glx.build import model_kwargs
from glx.models import ExactGPModel
from glx.planning import (
    LbfgsbPlanner,
    point_entropy,
    reach_cost,
    trajectory_entropy,
)
from glx.systems import CartPole

D = torch.float64


@pytest.mark.parametrize("center, expected", [
    ([0.3, -0.2, 0.5], [0.3, -0.2, 0.5]),     # interior optimum
    ([2.0, -3.0, 0.5], [1.0, -1.0, 0.5]),     # optimum clipped to a corner/edge
])
def test_planner_finds_bounded_quadratic_optimum(center, expected):
    c = torch.tensor(center, dtype=D)
    scales = torch.tensor([1.0, 10.0, 0.1], dtype=D)

    def objective(x):
        return (((x - c) ** 2) * scales).sum(-1)

    lo, hi = -torch.ones(3, dtype=D), torch.ones(3, dtype=D)
    res = LbfgsbPlanner(restarts=4, maxiter=100).minimize(
        objective, lo, hi, torch.Generator().manual_seed(0))
    torch.testing.assert_close(res.x, torch.tensor(expected, dtype=D), atol=1e-6, rtol=0)
    assert res.fvals.shape == (4,) and res.iterations.shape == (4,)
    assert res.fval == pytest.approx(float(res.fvals.min()))
    assert bool((res.fvals - res.fval).abs().max() < 1e-8)  # convex: all restarts agree


def test_restarts_are_independent_problems():
    """A restart's result does not depend on the other restarts in the batch."""
    def objective(x):  # two minima, at -0.7 and 0.6
        return ((x**2 - 0.5) ** 2 + 0.1 * x).sum(-1)

    lo, hi = -torch.ones(1, dtype=D), torch.ones(1, dtype=D)
    inits = torch.tensor([[-0.9], [0.3], [0.95]], dtype=D)
    together = LbfgsbPlanner(restarts=3, maxiter=100).minimize(
        objective, lo, hi, torch.Generator(), initial=inits)
    alone = LbfgsbPlanner(restarts=1, maxiter=100)
    for k in range(3):
        single = alone.minimize(objective, lo, hi, torch.Generator(), initial=inits[k:k + 1])
        # the same iterations; a batch of one may round apart from a batch of three:
        # 64 ulps of the objective's size (|f| < 2 on the box)
        assert float(single.fvals[0]) == pytest.approx(float(together.fvals[k]),
                                                       abs=ulps(2, 64))
        assert int(single.iterations[0]) == int(together.iterations[k])
    assert float(together.x) < 0  # the best restart is the global minimum near -0.72


def _gp(n=60):
    sys = CartPole()
    gen = torch.Generator().manual_seed(0)
    actions = sys.sample_actions(n, gen)
    f = sys.features(sys.rollout(actions))
    model = ExactGPModel(**model_kwargs(sys), fit_maxiter=80)
    model.fit(f[:-1], actions, f[1:])
    return sys, model, f


def test_objective_gradients_match_finite_differences():
    sys, model, f = _gp()
    gen = torch.Generator().manual_seed(1)
    # away from the training inputs, where the variance is far above round-off
    f0 = (f[3:5] + torch.tensor([0.5, 0.3, 0.1, -0.1, 0.4], dtype=D)).requires_grad_(True)
    acts = (torch.rand(2, 4, 1, generator=gen, dtype=D) * 4 - 2).requires_grad_(True)
    target = f[20].detach()
    q, r = torch.ones(5, dtype=D), torch.full((1,), 0.1, dtype=D)
    for fn in (lambda a, b: point_entropy(model, a, b[:, 0]),
               lambda a, b: trajectory_entropy(model, a, b),
               lambda a, b: reach_cost(model, a, b, target, q, r, 10 * q)):
        # eps 1e-4: a variance near the noise floor (~1e-6) makes smaller steps round-off bound
        assert torch.autograd.gradcheck(fn, (f0, acts), eps=1e-4, atol=2e-3, rtol=1e-3)


def test_mean_rollout_shapes_and_consistency():
    sys, model, f = _gp()
    acts = torch.zeros(3, 5, 1, dtype=D)
    states, var = model.mean_rollout(f[:3], acts)
    assert states.shape == (3, 6, 5) and var.shape == (3, 5, 5)
    m, v = model.predict(states[:, 2], acts[:, 2])
    torch.testing.assert_close(states[:, 3], m)
    torch.testing.assert_close(var[:, 2], v)


def test_reach_cost_steers_a_gp_of_a_linear_system_to_a_target():
    a = torch.tensor([[1.0, 0.1], [0.0, 1.0]], dtype=D)
    b = torch.tensor([[0.005], [0.1]], dtype=D)
    gen = torch.Generator().manual_seed(0)
    x = torch.rand(300, 2, generator=gen, dtype=D) * 4 - 2
    u = torch.rand(300, 1, generator=gen, dtype=D) * 2 - 1
    x_next = x @ a.T + u @ b.T
    model = ExactGPModel(input_low=[-2.5, -2.5, -1.0], input_high=[2.5, 2.5, 1.0], d_f=2,
                         target="delta", fit_maxiter=100)
    model.fit(x, u, x_next)
    target = torch.tensor([1.0, 0.0], dtype=D)
    M = 25
    q, r = torch.tensor([1.0, 0.1], dtype=D), torch.tensor([1e-3], dtype=D)

    def objective(z):
        return reach_cost(model, torch.zeros(len(z), 2, dtype=D), z.reshape(len(z), M, 1),
                          target, q, r, 50 * q)

    res = LbfgsbPlanner(restarts=3, maxiter=200).minimize(
        objective, -torch.ones(M, dtype=D), torch.ones(M, dtype=D), gen)
    xt = torch.zeros(2, dtype=D)
    for ut in res.x.reshape(M, 1):   # apply to the TRUE linear system
        xt = a @ xt + b @ ut
    assert float((xt - target).norm()) < 0.1


def test_objective_values_match_hand_written_loops():
    """Eqs. 14 and 16/17 written out step by step with model.predict."""
    sys, model, f = _gp()
    gen = torch.Generator().manual_seed(2)
    f0 = f[5:7] + 0.05
    acts = torch.rand(2, 6, 1, generator=gen, dtype=D) * 7 - 3.5
    target = f[30] + 0.1
    q = torch.tensor([1.0, 2.0, 3.0, 4.0, 5.0], dtype=D)
    qf, r = 10 * q + 1, torch.tensor([0.3], dtype=D)
    for b in range(2):
        x, cost, entropy = f0[b:b + 1], 0.0, 0.0
        for t in range(6):
            cost += float(((x - target) ** 2 * q).sum() + (acts[b, t] ** 2 * r).sum())
            mean, var = model.predict(x, acts[b, t][None])
            entropy += float(0.5 * torch.log(2 * torch.pi * torch.e * var).sum())
            x = mean
        cost += float(((x - target) ** 2 * qf).sum())
        got_cost = reach_cost(model, f0, acts, target, q, r, qf)[b]
        got_entropy = trajectory_entropy(model, f0, acts)[b]
        # batched vs single-row matmuls round differently: ~1e-12 in the states, but
        # ln var near the noise floor (var ~ 1e-6, from sf2 - |L^-1 k|^2) turns that
        # into ~1e-9 relative in the entropy sum
        assert float(got_cost) == pytest.approx(cost, rel=1e-9)
        assert float(got_entropy) == pytest.approx(entropy, rel=1e-8)
