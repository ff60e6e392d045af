"""The field's objectives (glx.planning.baselines) against independent computations, and
greedy's choice against a brute-force search."""

from __future__ import annotations

import math

import pytest
import torch
from test_information import _gpytorch_covariance
from tolerances import ulps
from torch.distributions import MultivariateNormal

from glx.build import model_kwargs
from glx.models import ExactGPModel
from glx.planning.baselines import (
    conditional_information,
    optimistic_information,
    variance_reduction,
    variance_share,
)
from glx.planning.covariances import ReferenceSet
from glx.systems import CartPole

# its module-scoped fixtures are built once: its tests share one xdist worker
pytestmark = pytest.mark.xdist_group(__name__)

D = torch.float64


@pytest.fixture(scope="module")
def fitted():
    system = CartPole()
    gen = torch.Generator().manual_seed(0)
    actions = system.sample_actions(60, gen)
    f = system.features(system.rollout(actions))
    model = ExactGPModel(**model_kwargs(system), noise_bounds=(1e-4, 0.1))
    model.fit(f[:-1], actions, f[1:])
    return system, model, gen


def _hand_rollout(model, f, actions, eta=None, beta=0.0):
    """A rollout step by step through ``predict``: states and latent variances."""
    noise = model.noise_variance()
    states, latents = [f], []
    for t in range(actions.shape[1]):
        mean, var = model.predict(f, actions[:, t])
        latent = var - noise
        f = mean if eta is None else mean + beta * latent.clamp_min(0).sqrt() * eta[:, t]
        states.append(f)
        latents.append(latent)
    return torch.stack(states, 1), torch.stack(latents, 1)


def test_variance_share_is_the_summed_latent_variance_over_the_prior(fitted):
    system, model, gen = fitted
    f0 = system.features(system.sample_states(2, gen))
    actions = system.sample_actions(14, gen).reshape(2, 7, -1)
    _, latent = _hand_rollout(model, f0, actions)
    prior = model.outputscale * model.y_scale**2  # sf2 in output units
    expected = (latent[:, 2:] / prior).sum((-1, -2))
    torch.testing.assert_close(variance_share(model, f0, actions, start=2), expected,
                               rtol=1e-9, atol=0)
    assert bool((latent / prior <= 1 + 1e-9).all())  # a share: never above the prior


def test_opax_objective_along_a_hand_written_hallucinated_rollout(fitted):
    system, model, gen = fitted
    f0 = system.features(system.sample_states(2, gen))
    actions = system.sample_actions(12, gen).reshape(2, 6, -1)
    eta = 2 * torch.rand(2, 6, 5, generator=gen, dtype=D) - 1
    _, latent = _hand_rollout(model, f0, actions, eta, beta=1.5)
    expected = torch.log(1 + latent / model.noise_variance()).sum((-1, -2))
    torch.testing.assert_close(optimistic_information(model, f0, actions, eta, 1.5), expected,
                               rtol=1e-9, atol=0)
    # beta = 0 is the mean rollout: the information along it, eta playing no part
    flat = optimistic_information(model, f0, actions, eta, 0.0)
    torch.testing.assert_close(flat, optimistic_information(model, f0, actions, -eta, 0.0))


def test_imspe_is_the_integrated_variance_before_minus_after_the_observations(fitted):
    """From GPyTorch's joint covariance of (tau, R): tr Sigma_RR - tr Sigma_RR|y_tau, per
    output, weighted."""
    system, model, gen = fitted
    fr, ur = system.features(system.sample_states(15, gen)), system.sample_actions(15, gen)
    reference = ReferenceSet.build(model, fr, ur)
    f0 = system.features(system.x0).expand(2, -1)
    actions = system.sample_actions(10, gen).reshape(2, 5, -1)
    weights = torch.tensor([1.0, 2.0, 0.5, 3.0, 1.5], dtype=D)
    value = variance_reduction(model, f0, actions, reference, weights)
    states, _ = model.mean_rollout(f0, actions, variance=False)
    noise = model.noise_variance()
    for b in range(2):
        joint = _gpytorch_covariance(model, torch.cat([states[b, :-1], fr]),
                                     torch.cat([actions[b], ur]))
        expected = 0.0
        for j in range(5):
            t_t, t_r, r_r = joint[j, :5, :5], joint[j, :5, 5:], joint[j, 5:, 5:]
            post = r_r - t_r.T @ torch.linalg.solve(t_t + noise[j] * torch.eye(5, dtype=D),
                                                    t_r)
            expected += float(weights[j] * (r_r.trace() - post.trace()))
        assert float(value[b]) == pytest.approx(expected, rel=1e-6)


def test_reach_given_its_prefix_is_the_conditional_mutual_information(fitted):
    """I(y_seg; f | D, y_prefix) = H(y_seg | y_prefix) - H(noise), from GPyTorch's joint
    covariance of the rollout's inputs."""
    system, model, gen = fitted
    f0 = system.features(system.x0).expand(2, -1)
    actions = system.sample_actions(14, gen).reshape(2, 7, -1)
    start = 4
    value = conditional_information(model, f0, actions, start)
    states, _ = model.mean_rollout(f0, actions, variance=False)
    noise = model.noise_variance()
    for b in range(2):
        cov = _gpytorch_covariance(model, states[b, :-1], actions[b])
        expected = 0.0
        for j in range(5):
            y = cov[j] + noise[j] * torch.eye(7, dtype=D)
            p, s = slice(0, start), slice(start, 7)
            cond = y[s, s] - y[s, p] @ torch.linalg.solve(y[p, p], y[p, s])
            h = MultivariateNormal(torch.zeros(3, dtype=D), cond).entropy()
            h_noise = 0.5 * 3 * math.log(2 * math.pi * math.e * float(noise[j]))
            expected += float(h) - h_noise
        assert float(value[b]) == pytest.approx(expected, rel=1e-6)
    # with no prefix it is the joint information of the whole rollout
    from glx.planning.objectives import trajectory_information
    torch.testing.assert_close(conditional_information(model, f0, actions, 0),
                               trajectory_information(model, f0, actions), rtol=1e-10, atol=0)


def test_greedy_takes_the_action_of_largest_next_variance(fitted):
    """Its one-step problem against a dense grid of the cart-pole's one action."""
    from glx.methods import Greedy
    from glx.planning import LbfgsbPlanner

    system, model, gen = fitted
    method = Greedy(rollout_length=5, planner=LbfgsbPlanner(restarts=8))
    proposal = method.propose(model, system, torch.Generator().manual_seed(0))
    assert proposal.actions.shape == (5, 1) and bool((proposal.actions == proposal.actions[0])
                                                     .all())
    grid = torch.linspace(float(system.u_min), float(system.u_max), 2001, dtype=D)[:, None]
    f0 = system.features(system.x0).expand(len(grid), -1)
    values = variance_share(model, f0, grid[:, None, :])
    chosen = variance_share(model, f0[:1], proposal.actions[None, :1])
    assert float(chosen) >= float(values.max()) - 1e-6


def test_a_planning_noise_floor_raises_the_noise_and_keeps_the_rest(fitted):
    from glx.models.views import NoiseFloor
    system, model, gen = fitted
    f, u = system.features(system.sample_states(6, gen)), system.sample_actions(6, gen)
    floor = (1e-2 * model.target_spread()) ** 2
    view = NoiseFloor.of(model, 1e-2)
    mean, var = model.predict(f, u)
    vmean, vvar = view.predict(f, u)
    assert torch.equal(vmean, mean)
    torch.testing.assert_close(view.noise_variance(), torch.maximum(model.noise_variance(),
                                                                     floor))
    extra = torch.maximum(model.noise_variance(), floor) - model.noise_variance()
    # var + extra - var: one rounding of values up to the variances' size
    torch.testing.assert_close(vvar - var, extra.expand_as(var), rtol=0,
                               atol=ulps(float(vvar.max()), 4))
    assert NoiseFloor.of(model, 0.0) is model and view.n_train == model.n_train
    pts = view.covariance_points(f, u)  # delegated: the latent covariance is the model's
    assert torch.equal(view.covariance(pts, pts), model.covariance(pts, pts))


def test_reference_draws_per_seed_per_iteration_and_kept_within_one():
    from types import SimpleNamespace

    from glx.methods.mi import ReferenceDraw
    from glx.systems import DoubleIntegrator

    system = DoubleIntegrator()
    fitted, grown = SimpleNamespace(n_train=20), SimpleNamespace(n_train=30)
    fixed = ReferenceDraw(8, seed=5, redraw=False)
    a = fixed.inputs(system, fitted)
    assert all(torch.equal(x, y) for x, y in zip(a, fixed.inputs(system, grown), strict=True))
    assert all(torch.equal(x, y) for x, y in zip(a, ReferenceDraw(8, 5, False).inputs(system),
                                                  strict=True))  # a resumed run: the same
    assert not torch.equal(a[0], ReferenceDraw(8, 6, False).inputs(system)[0])  # per seed
    redraw = ReferenceDraw(8, seed=5, redraw=True)
    first = redraw.inputs(system, fitted)
    # a re-plan in the same iteration keeps the set, though the conditioned model grew
    kept = redraw.inputs(system, grown, keep=True)
    assert all(torch.equal(x, y) for x, y in zip(first, kept, strict=True))
    # the next iteration's opening plan (a refit on more data) draws anew, reproducibly
    nxt = redraw.inputs(system, grown)
    assert not torch.equal(first[0], nxt[0])
    again = ReferenceDraw(8, seed=5, redraw=True).inputs(system, grown)
    assert all(torch.equal(x, y) for x, y in zip(nxt, again, strict=True))


def test_reach_given_its_prefix_is_nan_where_the_prefix_has_no_factor(fitted, monkeypatch):
    """A prefix covariance that is not positive definite (here: negated) gives NaN, which
    drops the restart, rather than a finite value from a partial factor."""
    system, model, gen = fitted
    f0 = system.features(system.x0).expand(2, -1)
    actions = system.sample_actions(14, gen).reshape(2, 7, -1)
    real = type(model).covariance

    def broken(self, a, b):
        cov = real(self, a, b).clone()
        cov[0, :, :4, :4] = -cov[0, :, :4, :4] - torch.eye(4, dtype=D)  # the first rollout
        return cov

    monkeypatch.setattr(type(model), "covariance", broken)
    value = conditional_information(model, f0, actions, 4)
    assert math.isnan(float(value[0])) and math.isfinite(float(value[1]))
