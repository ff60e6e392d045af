"""The batched eq. 3, its closed-form gradient and the per-output fit."""

from __future__ import annotations

import math

import pytest
import torch
from conftest import random_rollout
from tolerances import ulps

from glx.build import model_kwargs
from glx.models import ExactGPModel
from glx.models import gpytorch_reference as ref_gp
from glx.models.mll import log_marginal_likelihood, maximise_mll, mll_and_grad
from glx.systems import CartPole

D = torch.float64


def _problem(n=60, d=3, b=4, seed=0):
    gen = torch.Generator().manual_seed(seed)
    z = torch.rand(n, d, generator=gen, dtype=D) * 2 - 1
    y = torch.stack([torch.sin(3 * z[:, 0] + k) + 0.3 * z[:, -1] ** 2 for k in range(b)])
    theta = torch.randn(b, d + 2, generator=gen, dtype=D) * 0.3
    theta[:, -1] = math.log(1e-3)
    return z, y, theta


def test_eq3_matches_gpytorch_exact_marginal_log_likelihood():
    from gpytorch.mlls import ExactMarginalLogLikelihood

    sys_ = CartPole()
    a, f = random_rollout(sys_, 80, 1)
    model = ExactGPModel(**model_kwargs(sys_), noise_bounds=(1e-4, 0.1))
    model.fit(f[:-1], a, f[1:])
    z, y = ref_gp.gp_data(model)
    ours = log_marginal_likelihood(z, y, model.lengthscale, model.outputscale, model.noise)
    gp = ref_gp.fitted_gpytorch_model(model)
    gp.train()
    with ref_gp.exact_settings():
        ref = ExactMarginalLogLikelihood(gp.likelihood, gp)(gp(*gp.train_inputs), y) * len(z)
    # two implementations through K's factor (condition number 3.4e7 here): measured
    # 1.7e-12 apart, relative; the worst-case bound kappa eps (7e-9) is needlessly loose,
    # and 1e-10 leaves a margin of 60
    torch.testing.assert_close(ours, ref.detach(), rtol=1e-10, atol=0)


def test_closed_form_gradient_matches_autograd():
    z, y, theta = _problem()
    mll, grad = mll_and_grad(z, y, theta)
    t = theta.clone().requires_grad_(True)
    e = t.exp()
    ref = log_marginal_likelihood(z, y, e[:, :3], e[:, 3], e[:, 4])
    (ref_grad,) = torch.autograd.grad(ref.sum(), t)
    # the same eq. 3 in place and out of place (identical here): a few roundings
    torch.testing.assert_close(mll, ref.detach(), rtol=ulps(1, 64), atol=0)
    # the closed form against autograd through the factor: measured 1.2e-11 apart at
    # |grad| <= 2.3e3 (5e-15 relative); the tolerance is 1e-8 relative
    torch.testing.assert_close(grad, ref_grad, rtol=1e-8, atol=1e-8)


def test_a_kernel_without_cholesky_factor_is_nan_not_an_error():
    z, y, theta = _problem(n=10)
    z = torch.cat([z, z])  # duplicated inputs: singular without noise
    y = torch.cat([y, y], dim=1)
    theta[:, -1] = -200.0  # noise variance e^-200
    mll, grad = mll_and_grad(z, y, theta)
    assert torch.isnan(mll).all() and torch.isnan(grad).all()


def test_each_output_is_its_own_problem():
    """An output's result does not depend on the other outputs in the batch."""
    z, y, _ = _problem(b=3)
    starts = torch.ones(3, 2, 5, dtype=D)
    starts[:, 1] = torch.tensor([0.3, 2.0, 0.7, 0.5, 1e-3], dtype=D)
    bounds = torch.tensor([[0.05, 50.0]] * 3 + [[1e-3, 1e3], [1e-6, 0.1]], dtype=D)
    together = maximise_mll(z, y, starts, bounds)
    for j in range(3):
        alone = maximise_mll(z, y[j:j + 1], starts[j:j + 1], bounds)
        # the same iterations; batches of other sizes may take other BLAS kernels
        # (identical here): a few ulps of eq. 3 a step
        torch.testing.assert_close(alone.mll, together.mll[j:j + 1], rtol=ulps(1, 1024),
                                   atol=0)
        assert alone.iterations == together.iterations[j:j + 1]
    # the best start wins: its eq. 3 is the largest of the starts run one at a time
    for j in range(3):
        per_start = [float(maximise_mll(z, y[j:j + 1], starts[j:j + 1, k:k + 1], bounds).mll)
                     for k in range(2)]
        assert float(together.mll[j]) == pytest.approx(max(per_start), rel=ulps(1, 1024))


@pytest.mark.parametrize("seed", [0, 1])
def test_the_batched_fit_is_at_least_as_good_as_botorch(seed):
    sys_ = CartPole()
    a, f = random_rollout(sys_, 120, seed)
    results = {}
    for fitter in ("botorch", "batched"):
        model = ExactGPModel(**model_kwargs(sys_), fitter=fitter)
        results[fitter] = model.fit(f[:-1], a, f[1:])["mll"]
    assert results["batched"] >= results["botorch"] - 1e-4 * abs(results["botorch"])


def test_warm_start_is_the_previous_fit():
    sys_ = CartPole()
    a, f = random_rollout(sys_, 90, 3)
    model = ExactGPModel(**model_kwargs(sys_), fit_starts=2)
    first = model.fit(f[:60], a[:60], f[1:61])
    assert len(first["best_start"]) == 5
    again = model.fit(f[:60], a[:60], f[1:61])  # same data: the previous fit is optimal
    assert again["mll"] >= first["mll"] - 1e-9 * abs(first["mll"])
    assert set(again["best_start"]) <= {0, 1}  # initial and previous only (fit_starts=2)
