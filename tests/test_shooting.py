"""Multiple-shooting steering (glx.planning.shooting): the batched linearisation against
autograd, the condensed sensitivities against a direct computation, the solver against
the exact optimum of a linear problem and against single-shooting LM on the GP, and the
defects it reports."""

from __future__ import annotations

import pytest
import torch
from conftest import compose_cfg
from tolerances import ulps

from glx.build import build, model_kwargs
from glx.models import ExactGPModel
from glx.models.base import DynamicsModel
from glx.planning.base import Steering
from glx.planning.least_squares import solve_bounded
from glx.planning.objectives import reach_cost, reach_residuals
from glx.planning.shooting import _Lifted, solve_shooting
from glx.systems import CartPole

# its module-scoped fixtures are built once: its tests share one xdist worker
pytestmark = pytest.mark.xdist_group(__name__)

D = torch.float64


@pytest.fixture(scope="module", params=[{}, {"target": "delta"}, {"drop_invariant": True}])
def gp(request):
    system = CartPole()
    gen = torch.Generator().manual_seed(0)
    actions = system.sample_actions(80, gen)
    f = system.features(system.rollout(actions))
    model = ExactGPModel(**model_kwargs(system), **request.param)
    model.fit(f[:-1], actions, f[1:])
    return system, model


def test_the_batched_jacobian_is_autograds(gp):
    """The closed-form mean and Jacobians at many points at once against the base class's
    reverse mode through predict_mean (delta targets: the identity added; a dropped
    input: a zero column)."""
    system, model = gp
    gen = torch.Generator().manual_seed(1)
    f, u = system.features(system.sample_states(12, gen)), system.sample_actions(12, gen)
    ours = model.mean_jacobian(f, u)
    ref = DynamicsModel.mean_jacobian(model, f, u)
    # the batched kernel rounds apart from the predictor's (exp of log sf2 - d^2 / 2 with
    # cached terms): relative errors of a few hundred ulps of the exponent's terms (up to
    # |z|^2 ~ 1e2 after scaling) in every kernel entry, summed over the data; measured up
    # to 6.7e-10 = 1.7x the former 1e3-ulp bound on one CPU, so 1e4 ulps (a 6x margin)
    scale = [float(r.abs().max()) for r in ref]
    for a, b, s in zip(ours, ref, scale, strict=True):
        torch.testing.assert_close(a, b, rtol=0, atol=ulps(s * 1e2, 1e4))
    if model.ignored_inputs:  # y is no input, and its output a difference: dy'/dy = e_0
        unit = torch.zeros(5, dtype=D)
        unit[0] = 1.0
        assert bool((ours[1][..., 0] == unit).all())


def _lq(seed: int = 0, horizon: int = 6):
    """A linear system x_{t+1} = A x_t + B u_t as a Steering problem."""
    gen = torch.Generator().manual_seed(seed)
    a = torch.eye(2, dtype=D) + 0.1 * torch.randn(2, 2, generator=gen, dtype=D)
    bm = torch.randn(2, 1, generator=gen, dtype=D)

    def linearise(f, u):
        mean = f @ a.T + u @ bm.T
        return mean, a.expand(len(f), 2, 2), bm.expand(len(f), 2, 1)

    f0 = torch.tensor([1.0, -0.5], dtype=D)

    def rollout(actions):
        x, out = f0.expand(len(actions), 2), [f0.expand(len(actions), 2)]
        for t in range(actions.shape[1]):
            x = x @ a.T + actions[:, t] @ bm.T
            out.append(x)
        return torch.stack(out, 1)

    q, r, qt = torch.ones(2, dtype=D), torch.full((1,), 0.1, dtype=D), torch.full((2,), 5.0,
                                                                                dtype=D)
    target = torch.tensor([0.3, 0.2], dtype=D)
    return Steering(f0, target, q, r, qt, horizon, linearise, rollout), a, bm


def test_condensing_gives_the_linearised_rollout_and_its_jacobian():
    """From a lifted trajectory with defects: S and x + s against a direct step-by-step
    propagation of the linearised dynamics (on a linear system, the rollout itself)."""
    problem, a, bm = _lq()
    gen = torch.Generator().manual_seed(2)
    u = torch.randn(3, 6, generator=gen, dtype=D)
    states = problem.rollout(u.reshape(3, 6, 1)) + 0.1 * torch.randn(3, 7, 2, generator=gen,
                                                                      dtype=D)
    states[:, 0] = problem.f0
    lin, sens = _Lifted.at(problem, u, states).condensed()
    # on a linear system, closing every defect gives the rollout of the same actions
    torch.testing.assert_close(lin, problem.rollout(u.reshape(3, 6, 1)), rtol=0,
                               atol=ulps(float(lin.abs().max()), 64))
    # S_t = d x_t / d u: column s is A^(t-1-s) B for s < t
    for t in range(7):
        for s in range(6):
            expected = torch.linalg.matrix_power(a, t - 1 - s) @ bm if s < t else 0 * bm
            torch.testing.assert_close(sens[0, t, :, s:s + 1], expected, rtol=0,
                                       atol=ulps(10, 64))


def test_on_a_linear_problem_it_reaches_the_exact_optimum():
    """A linear system and a quadratic cost: one Gauss-Newton step is the optimum, which
    the unconstrained normal equations give exactly (no bound active)."""
    problem, a, bm = _lq()
    lower, upper = -10 * torch.ones(6, dtype=D), 10 * torch.ones(6, dtype=D)
    u0 = torch.zeros(2, 6, dtype=D)
    u0[1] = 0.5
    res = solve_shooting(problem, u0, lower, upper, maxiter=20)
    states, jac = problem.rollout(torch.zeros(1, 6, 1, dtype=D)), None
    # the optimum by the normal equations of the condensed least squares
    from glx.planning.objectives import reach_residuals_of
    sens = torch.zeros(1, 7, 2, 6, dtype=D)
    for t in range(1, 7):
        sens[0, t] = a @ sens[0, t - 1]
        sens[0, t, :, t - 1] += bm[:, 0]
    r0, jac = reach_residuals_of(states, sens, torch.zeros(1, 6, 1, dtype=D), problem.target,
                                 problem.q, problem.r, problem.q_t)
    best = torch.linalg.lstsq(jac[0], -r0[0][:, None]).solution[:, 0]
    for k in range(2):
        torch.testing.assert_close(res.x[k], best, rtol=0, atol=1e-9)
    assert bool(res.converged.all()) and float(res.defect.max()) < 1e-8


@pytest.fixture(scope="module")
def steering_problem():
    """A cart-pole GP and a reachable target (a state of the data), eq. 14's weights."""
    cfg = compose_cfg(["method=sepa"], shrink=False)
    system, model, method, _ = build(cfg)
    gen = torch.Generator().manual_seed(0)
    actions = system.sample_actions(120, gen)
    f = system.features(system.rollout(actions))
    model.fit(f[:-1], actions, f[1:])
    return system, model, method


def test_it_reaches_single_shooting_lms_cost_on_reachable_targets(steering_problem):
    """On targets the GP can reach, multiple shooting ends at single-shooting LM's reach
    cost (or lower), with its defects closed."""
    system, model, method = steering_problem
    q, r, qt = method.weights(system, model)
    f0 = system.features(system.x0)
    horizon = 20
    lower, upper = system.u_min.repeat(horizon), system.u_max.repeat(horizon)
    u0 = torch.zeros(4, horizon, dtype=D)
    u0[1:] = lower + (upper - lower) * torch.rand(3, horizon, generator=torch.Generator()
                                                  .manual_seed(3), dtype=D)
    data = system.features(system.rollout(system.sample_actions(
        20, torch.Generator().manual_seed(4))))
    def rollout(a):
        return model.mean_rollout(f0.expand(len(a), -1), a, variance=False)[0]

    for target in data[[8, 14, 20]]:
        problem = Steering(f0, target, q, r, qt, horizon, model.mean_jacobian, rollout)

        def residuals(z, target=target):
            return reach_residuals(model, f0.expand(len(z), -1), z.reshape(len(z), horizon, 1),
                                   target, q, r, qt)

        with torch.no_grad():
            ms = solve_shooting(problem, u0, lower, upper, maxiter=100)
            lm = solve_bounded(residuals, u0, lower, upper, maxiter=100)
            ms_cost = reach_cost(model, f0.expand(4, -1), ms.x.reshape(4, horizon, 1), target,
                                 q, r, qt)
        assert float(ms_cost.min()) <= float(lm.cost.min()) * (1 + 1e-5)
        best = int(ms_cost.argmin())
        assert float(ms.defect[best]) < 1e-4  # the lifted states are the rollout's


def test_the_planner_reports_the_defect_and_scores_the_single_shooting_rollout(
        steering_problem):
    """planner.least_squares=ms: the best restart is the one whose executed actions'
    single-shooting rollout costs least, and its remaining defect is recorded."""
    from glx.planning import LbfgsbPlanner

    system, model, method = steering_problem
    method.planner = LbfgsbPlanner(least_squares="ms", lm_restarts=3, ms_maxiter=15)
    target = system.rollout(system.sample_actions(30, torch.Generator().manual_seed(5)))[25]
    actions, res = method.steer(model, system, target, 20, torch.Generator().manual_seed(1))
    info = res.summary("steer")
    assert info["steer/defect"] == res.defect >= 0
    q, r, qt = method.weights(system, model)
    f0 = system.features(system.x0)
    expected = reach_cost(model, f0[None], actions[None], system.features(target), q, r, qt)
    # the same single-shooting rollout, of a batch of one here and of three in the planner:
    # batched products round apart, and 20 steps carry it on (measured 8e-11, relative)
    assert res.fval == pytest.approx(float(expected[0]), rel=1e-9)
    assert res.fval == float(res.fvals.min())


def test_the_double_integrator_reaches_a_reachable_target_as_closely_as_lm():
    """The premise test of single-shooting LM (test_premises), with multiple shooting: the
    true system ends at least as close to each reachable target."""
    cfg = compose_cfg(["system=double_integrator", "method=sepa", "planner.restarts=4",
                       "planner.maxiter=100"], shrink=False)
    system, model, method, _ = build(cfg)
    gen = torch.Generator().manual_seed(0)
    x, u = system.sample_states(200, gen), system.sample_actions(200, gen)
    model.fit(x, u, system.step(x, u))
    from glx.planning import LbfgsbPlanner

    for target in ([1.0, 0.0], [-0.8, 0.0], [0.5, 0.5]):
        t = torch.tensor(target, dtype=D)
        end = {}
        for solver in ("lm", "ms"):
            method.planner = LbfgsbPlanner(least_squares=solver, ms_maxiter=100)
            actions, _ = method.steer(model, system, t, 30, torch.Generator().manual_seed(1))
            states = system.rollout(system.clip(actions))
            end[solver] = float(((states[-1] - t) / system.normalising_scale()).norm())
        assert end["ms"] <= end["lm"] + 1e-6, end
