"""The bounded Levenberg-Marquardt solver against scipy's least-squares solvers."""

from __future__ import annotations

import numpy as np
import pytest
import torch
from scipy.optimize import least_squares, lsq_linear
from tolerances import ulps

from glx.planning.least_squares import solve_bounded

# its module-scoped fixtures are built once: its tests share one xdist worker
pytestmark = pytest.mark.xdist_group(__name__)

D = torch.float64


def _linear(a: torch.Tensor, y: torch.Tensor):
    def residuals(x):
        r = x @ a.T - y
        return r, a.expand(len(x), *a.shape)
    return residuals


@pytest.mark.parametrize("seed", range(4))
def test_bounded_linear_least_squares_matches_scipy(seed):
    gen = torch.Generator().manual_seed(seed)
    a = torch.randn(12, 5, generator=gen, dtype=D)
    y = 3 * torch.randn(12, generator=gen, dtype=D)
    lo, hi = -torch.ones(5, dtype=D), torch.ones(5, dtype=D)
    ref = lsq_linear(a.numpy(), y.numpy(), bounds=(lo.numpy(), hi.numpy()), tol=1e-14)
    x0 = lo + (hi - lo) * torch.rand(3, 5, generator=gen, dtype=D)
    res = solve_bounded(_linear(a, y), x0, lo, hi, maxiter=200)
    for k in range(3):
        # two solvers' stopping tests: x within scipy's own convergence (measured here
        # within 3.3e-9); the cost, flat at its minimum, to second order in that
        np.testing.assert_allclose(res.x[k].numpy(), ref.x, atol=1e-7)
        assert float(res.cost[k]) == pytest.approx(2 * ref.cost, rel=1e-9)
    assert bool(res.converged.all()) and bool((res.iterations < 200).all())


def _rosenbrock(x):
    r = torch.stack([10 * (x[:, 1] - x[:, 0] ** 2), 1 - x[:, 0]], dim=-1)
    jac = torch.zeros(len(x), 2, 2, dtype=x.dtype)
    jac[:, 0, 0], jac[:, 0, 1], jac[:, 1, 0] = -20 * x[:, 0], 10.0, -1.0
    return r, jac


@pytest.mark.parametrize("upper, expected", [(2.0, [1.0, 1.0]), (0.5, [0.5, 0.25])])
def test_nonlinear_with_an_active_bound_matches_scipy_trf(upper, expected):
    lo = torch.tensor([-2.0, -2.0], dtype=D)
    hi = torch.tensor([upper, 2.0], dtype=D)
    x0 = torch.tensor([[-1.2, 1.0], [0.0, -1.5], [1.9 if upper > 1 else 0.4, 1.9]], dtype=D)
    res = solve_bounded(_rosenbrock, x0, lo, hi, maxiter=300)
    ref = least_squares(lambda v: _rosenbrock(torch.tensor(v)[None])[0][0].numpy(),
                        x0[0].numpy(), bounds=(lo.numpy(), hi.numpy()), method="trf",
                        xtol=1e-15, ftol=1e-15, gtol=1e-15)
    np.testing.assert_allclose(ref.x, expected, atol=1e-6)
    for k in range(3):
        np.testing.assert_allclose(res.x[k].numpy(), expected, atol=1e-6)
        # no worse than scipy's, with an absolute slack for the zero minimum (upper = 2)
        assert float(res.cost[k]) <= 2 * ref.cost + 1e-12


def test_restarts_are_independent_problems():
    lo, hi = -2 * torch.ones(2, dtype=D), 2 * torch.ones(2, dtype=D)
    x0 = torch.tensor([[-1.2, 1.0], [0.3, 0.3], [1.5, -1.0]], dtype=D)
    together = solve_bounded(_rosenbrock, x0, lo, hi)
    for k in range(3):
        alone = solve_bounded(_rosenbrock, x0[k:k + 1], lo, hi)
        # the same iterations; a batch of one may take other BLAS kernels than a batch of
        # three (identical here), so the points agree to a few ulps of the path's scale
        # (|x| <= 2, 16 ulps a step over at most 100 steps)
        torch.testing.assert_close(alone.x[0], together.x[k], rtol=0, atol=ulps(2, 1600))
        assert int(alone.iterations[0]) == int(together.iterations[k])


@pytest.fixture(scope="module")
def gp_steering():
    import glx
    from glx.build import build

    cfg = glx.compose(["method=sepa", "planner.maxiter=200"])
    system, model, method, _ = build(cfg)
    gen = torch.Generator().manual_seed(0)
    actions = system.sample_actions(120, gen)
    f = system.features(system.rollout(actions))
    model.fit(f[:-1], actions, f[1:])
    return system, model, method


def test_the_rollout_jacobian_is_exact(gp_steering):
    """Forward mode through the fused predictor against reverse mode, output by output."""
    from glx.models.base import DynamicsModel

    system, model, _ = gp_steering
    gen = torch.Generator().manual_seed(3)
    a = system.sample_actions(3 * 9, gen).reshape(3, 9, -1)
    f0 = system.features(system.x0).expand(3, -1)
    states, jac = model.mean_rollout_jacobian(f0, a)
    ref_states, ref_jac = DynamicsModel.mean_rollout_jacobian(model, f0, a)
    # the states: the same predictions in two loops (identical here), 64 ulps of |x|
    torch.testing.assert_close(states, ref_states, rtol=0,
                               atol=ulps(float(states.abs().max()), 64))
    # forward and reverse mode sum the chain rule's products in other orders: measured
    # here 1.6e-12 apart at |J| <= 0.37 (4e-12 relative); 1e-10 leaves a margin of 60
    torch.testing.assert_close(jac, ref_jac, rtol=1e-9, atol=1e-10)
    assert bool((jac[:, 0] == 0).all())  # x0 does not depend on the actions


def test_lm_steering_reaches_lbfgsbs_cost_on_reachable_targets(gp_steering):
    """On targets the GP can reach, both solvers find the same minimum of eq. 14."""
    from glx.planning import LbfgsbPlanner

    system, model, method = gp_steering
    data_states = system.rollout(system.sample_actions(20, torch.Generator().manual_seed(4)))
    costs = {}
    for name in ("lm", "lbfgsb"):
        method.planner = LbfgsbPlanner(least_squares=name, restarts=4, lm_restarts=4)
        costs[name] = [method.steer(model, system, target, 20, torch.Generator().manual_seed(1))
                       [1].fval for target in data_states[[8, 14, 20]]]
    for lm, lb in zip(costs["lm"], costs["lbfgsb"], strict=True):
        assert lm <= lb * (1 + 1e-5), costs


def test_a_restart_no_step_can_improve_stops_unconverged():
    """Every trial's cost is NaN: the damping grows past its cap and the restart stops
    early, marked not converged (it never met a tolerance)."""
    x0 = torch.tensor([[0.5, -0.5]], dtype=D)

    def residuals(x):
        r = (x - 3.0) + torch.where(x == x0, 0.0, float("nan"))
        return r, torch.eye(2, dtype=D).expand(len(x), 2, 2)

    res = solve_bounded(residuals, x0, -5 * torch.ones(2, dtype=D), 5 * torch.ones(2, dtype=D))
    assert int(res.iterations[0]) < 100 and torch.equal(res.x, x0)
    assert not bool(res.converged[0])
