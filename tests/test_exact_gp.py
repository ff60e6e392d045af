"""The exact GP: fast predictor vs GPyTorch and vs a hand-written posterior."""

from __future__ import annotations

import pytest
import torch
from tolerances import condition_number, conditioned, reordered_sum

from glx.build import model_kwargs
from glx.models import DynamicsModel, ExactGPModel, ExactPredictor
from glx.models import gpytorch_reference as ref_gp
from glx.systems import CartPole

D = torch.float64


def _data(n=80, seed=0):
    sys = CartPole()
    gen = torch.Generator().manual_seed(seed)
    actions = sys.sample_actions(n, gen)
    states = sys.rollout(actions)
    f = sys.features(states)
    return sys, f[:-1], actions, f[1:]


def _model(sys, **kw):
    return ExactGPModel(**model_kwargs(sys), **kw)


def test_predictor_matches_hand_computed_posterior():
    """Eqs. 5 and 6 written out with numpy-style dense algebra for one output."""
    gen = torch.Generator().manual_seed(1)
    x = torch.rand(15, 2, generator=gen, dtype=D)
    y = torch.sin(3 * x[:, 0]) + x[:, 1] ** 2
    ls, sf2, sn2 = torch.tensor([0.3, 0.7], dtype=D), 1.7, 1e-3
    z = torch.rand(7, 2, generator=gen, dtype=D)

    def k(a, b):
        d = (a[:, None, :] - b[None, :, :]) / ls
        return sf2 * torch.exp(-0.5 * (d**2).sum(-1))

    kxx = k(x, x) + sn2 * torch.eye(15, dtype=D)
    mean_ref = k(z, x) @ torch.linalg.solve(kxx, y)
    var_ref = sf2 - (k(z, x) @ torch.linalg.solve(kxx, k(x, z))).diagonal()
    pred = ExactPredictor.build(x, y[None], ls[None], torch.tensor([sf2], dtype=D),
                                torch.tensor([sn2], dtype=D))
    mean, var = pred(z)
    # two solves of K (condition number kappa) in different orders: the mean's terms
    # k_i alpha_i and the variance's k' K^-1 k (at most sf2) round within kappa eps
    kappa, n = condition_number(kxx), len(x)
    alpha = torch.linalg.solve(kxx, y)
    torch.testing.assert_close(mean[:, 0], mean_ref, rtol=0,
                               atol=conditioned(kappa, n, sf2 * float(alpha.abs().sum())))
    torch.testing.assert_close(var[:, 0], var_ref, rtol=0, atol=conditioned(kappa, n, sf2))


@pytest.mark.parametrize("target", ["next", "delta"])
def test_fast_predictor_matches_gpytorch_posterior(target):
    """To 1e-8 in mean and variance, near the data and across the evaluation box.

    Two implementations of eqs. 5-6 round differently through K's Cholesky factor,
    whose condition number reaches 1e8 (noise floor 1e-4) to 2e10 (1e-6) here; the
    worst-case bound (``tolerances.conditioned``) would allow 1e-4, so the tolerance is
    a measured one: the differences measured here are at most 1.0e-9 in the mean and
    3.6e-10 in the variance (scaled units, where the signal variance is up to 300), and
    1e-8 leaves a margin of 10 while still failing on a missing noise term (1e-4) or a
    length-scale off by one part in 1e5. The box-wide comparison uses the libraries'
    common floor 1e-4.
    """
    sys, f, u, f_next = _data()
    gen = torch.Generator().manual_seed(3)
    for floor, (fq, uq) in [(1e-6, (f + 0.01, u)),
                            (1e-4, (sys.features(sys.sample_states(300, gen)),
                                    sys.sample_actions(300, gen)))]:
        model = _model(sys, target=target, noise_bounds=(floor, 0.1))
        model.fit(f, u, f_next)
        mean, var = model.predictor(torch.cat([fq, uq], -1))
        ref_mean, ref_var = ref_gp.reference_posterior(model, fq, uq)  # GP's scaled units
        s = model.y_scale
        torch.testing.assert_close(mean / s, ref_mean, rtol=0, atol=1e-8)
        torch.testing.assert_close(var / s**2, ref_var, rtol=0, atol=1e-8)
        # predict() = latent mean (+ f for delta targets), latent + noise variance
        m2, v2 = model.predict(fq, uq)
        base = fq if target == "delta" else 0
        torch.testing.assert_close(m2, base + ref_mean * s, rtol=0, atol=1e-7)
        torch.testing.assert_close(v2, (ref_var + model.noise) * s**2, rtol=0, atol=1e-8)


def test_predict_units_and_training_fit():
    sys, f, u, f_next = _data()
    model = _model(sys)
    model.fit(f, u, f_next)
    mean, var = model.predict(f, u)
    assert mean.shape == var.shape == f.shape
    assert bool((var > 0).all())
    # a noise-free simulator is interpolated closely at the training inputs
    assert float((mean - f_next).abs().max()) < 0.05


def test_log_likelihood_is_eq3_and_the_fit_raises_it():
    """Eq. 3 per output against torch's Gaussian log density and GPyTorch's MLL."""
    from gpytorch.mlls import ExactMarginalLogLikelihood
    from torch.distributions import MultivariateNormal

    sys, f, u, f_next = _data(50)
    model = _model(sys)
    report = model.fit(f, u, f_next)
    z, y = ref_gp.gp_data(model)
    ls, sf2, sn2 = model.lengthscale, model.outputscale, model.noise
    for j in range(len(sf2)):
        d = (z[:, None, :] - z[None, :, :]) / ls[j]
        k = sf2[j] * torch.exp(-0.5 * (d**2).sum(-1)) + sn2[j] * torch.eye(len(z), dtype=D)
        ref = MultivariateNormal(torch.zeros(len(z), dtype=D), k).log_prob(y[j])
        # K's condition number reaches ~1e9 at the noise floor: the two kernel
        # computations (centred expansion vs differences) agree to ~1e-9 in log|K|
        assert float(model.predictor.log_likelihood[j]) == pytest.approx(float(ref), rel=1e-8)
    gp = ref_gp.fitted_gpytorch_model(model)
    gp.train()
    with ref_gp.exact_settings():
        out = gp(*gp.train_inputs)
        total = ExactMarginalLogLikelihood(gp.likelihood, gp)(out, gp.train_targets)
    # GPyTorch's own path (its Cholesky of the same K, condition number up to ~1e9
    # at the noise floor) agrees to rounding
    assert report["mll"] == pytest.approx(float(total.detach().sum()) * len(z), rel=1e-7)
    # the fit raised eq. 3 above its starting point (all length-scales 1, sf2 = 1)
    start = ExactPredictor.build(torch.cat([f, u], -1), y, torch.ones_like(
        model.predictor.weight), torch.ones(5, dtype=D), torch.full((5,), 1e-4, dtype=D),
        input_scale=2 / (model.input_high - model.input_low))
    assert report["mll"] > float(start.log_likelihood.sum()) + 10
    # which L-BFGS-B stop ends the fit depends on rounding (on one CPU "stopped", an
    # abnormal line-search end): any stop whose result is used, never a failure
    assert report["status"] in ("converged", "maxiter", "line_search", "stopped")


def test_predict_is_differentiable_and_batched():
    sys, f, u, f_next = _data(40)
    model = _model(sys)
    model.fit(f, u, f_next)
    fq = f[:6].clone().reshape(2, 3, -1).requires_grad_(True)
    mean, var = model.predict(fq, u[:6].reshape(2, 3, -1))
    assert mean.shape == (2, 3, 5)
    (g,) = torch.autograd.grad(mean.sum() + var.sum(), fq)
    assert torch.isfinite(g).all() and g.abs().sum() > 0
    m2, v2 = model.predict(f[:6], u[:6])
    torch.testing.assert_close(mean.reshape(6, -1), m2)


def test_save_load_predicts_identically(tmp_path):
    sys, f, u, f_next = _data(40)
    model = _model(sys, target="delta", drop_invariant=True)
    model.fit(f, u, f_next)
    model.save(tmp_path / "model.pt")
    loaded = DynamicsModel.load(tmp_path / "model.pt")
    gen = torch.Generator().manual_seed(5)
    fq, uq = sys.features(sys.sample_states(50, gen)), sys.sample_actions(50, gen)
    for a, b in zip(model.predict(fq, uq), loaded.predict(fq, uq), strict=True):
        assert torch.equal(a, b)
    assert loaded.ignored_inputs == (0,) and loaded.target == "delta"
    for a, b, c in zip(model.train_data, loaded.train_data, (f, u, f_next), strict=True):
        assert torch.equal(a, b) and torch.equal(a, c)
    assert torch.equal(loaded.y_scale, model.outcome_transform.scale)
    with pytest.raises(RuntimeError, match="before fit"):
        _model(sys).train_data  # noqa: B018


def test_drop_invariant_makes_predictions_independent_of_y():
    sys, f, u, f_next = _data(60)
    model = _model(sys, drop_invariant=True)
    model.fit(f, u, f_next)
    shifted = f.clone()
    shifted[:, 0] += 5.0
    m1, v1 = model.predict(f, u)
    m2, v2 = model.predict(shifted, u)
    torch.testing.assert_close(v1, v2)
    torch.testing.assert_close(m2[:, 1:], m1[:, 1:])
    torch.testing.assert_close(m2[:, 0] - m1[:, 0], torch.full_like(m1[:, 0], 5.0))


@pytest.mark.parametrize("kw, match", [
    ({"target": "next_state"}, "model.target must be one of"),
    ({"noise_bounds": (0.1, 0.01)}, "noise_bounds"),
])
def test_bad_model_options(kw, match):
    sys = CartPole()
    with pytest.raises(ValueError, match=match):
        _model(sys, **kw)



@pytest.mark.parametrize("fitter, module, target", [
    ("batched", "glx.models.exact_gp", "maximise_mll"),
    ("botorch", "glx.models.gpytorch_reference", "fit_gpytorch_mll")])
def test_a_failed_fit_keeps_the_run_alive(monkeypatch, caplog, fitter, module, target):
    import importlib

    from botorch.exceptions.errors import ModelFittingError

    def fail(*args, **kwargs):
        raise ModelFittingError("All attempts to fit the model have failed.")

    monkeypatch.setattr(importlib.import_module(module), target, fail)
    sys, f, u, f_next = _data(30)
    model = _model(sys, fitter=fitter)
    with caplog.at_level("WARNING"):
        report = model.fit(f, u, f_next)
    assert "failed" in caplog.text and report["fallback"] == "initial"
    mean, var = model.predict(f, u)
    assert torch.isfinite(mean).all() and torch.isfinite(var).all()
    torch.testing.assert_close(model.outputscale, torch.ones(5, dtype=D))  # initial values


def test_line_search_stops_count_as_a_finished_fit():
    import warnings

    from botorch.exceptions.warnings import OptimizationWarning

    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        warnings.warn("ABNORMAL_TERMINATION_IN_LNSRCH", OptimizationWarning, stacklevel=1)
        warnings.warn("something else", UserWarning, stacklevel=1)
    assert [ref_gp.resolve_optimizer_warning(w) for w in caught] == [True, False]


@pytest.mark.parametrize("variance", [True, False])
def test_hand_written_backward_matches_autograd(variance):
    """The predictor's closed-form gradient against autograd through its own forward."""
    sys, f, u, f_next = _data(70)
    model = _model(sys, noise_bounds=(1e-4, 0.1))
    model.fit(f, u, f_next)
    pred = model.predictor
    gen = torch.Generator().manual_seed(4)
    z = torch.cat([sys.features(sys.sample_states(9, gen)), sys.sample_actions(9, gen)], -1)
    w_mean = torch.randn(9, 5, generator=gen, dtype=D)
    w_var = torch.randn(9, 5, generator=gen, dtype=D)

    def loss(mean, var):
        return (mean * w_mean).sum() + ((var * w_var).sum() if var is not None else 0.0)

    z1 = z.clone().requires_grad_(True)
    (g_ours,) = torch.autograd.grad(loss(*pred(z1, variance)), z1)
    z2 = z.clone().requires_grad_(True)
    mean, var, *_ = pred._forward(z2, variance)  # plain torch ops, autograd's gradient
    var = None if var is None else var.T * pred.var_scale
    (g_ref,) = torch.autograd.grad(loss(mean.T, var), z2)
    # the same derivative by hand and by autograd: sums over N = 80 training points of
    # terms up to |alpha| sf2 / l (scaled units), in other orders
    scale = float(pred.alpha.abs().max() * pred.outputscale.max() * pred.weight.abs().max())
    torch.testing.assert_close(g_ours, g_ref, rtol=0, atol=reordered_sum(80, 80 * scale))
    m1, v1 = pred(z, variance)
    assert torch.equal(m1, mean.T.detach()) and (v1 is None) == (not variance)


@pytest.mark.parametrize("kw", [{}, {"target": "delta"}, {"drop_invariant": True}])
def test_fused_rollout_matches_step_by_step_autograd(kw):
    """ExactGPModel.mean_rollout (one op, backprop in time by hand) against the base
    class's step-by-step rollout through predict, values and gradients."""
    from glx.models.base import DynamicsModel
    sys, f, u, f_next = _data(60)
    model = _model(sys, noise_bounds=(1e-4, 0.1), **kw)
    model.fit(f, u, f_next)
    gen = torch.Generator().manual_seed(6)
    f0 = sys.features(sys.sample_states(3, gen))
    acts = sys.sample_actions(3 * 7, gen).reshape(3, 7, 1)
    w_s, w_v = torch.randn(3, 8, 5, generator=gen, dtype=D), torch.randn(3, 7, 5, generator=gen,
                                                                          dtype=D)
    grads = []
    for rollout in (model.mean_rollout, lambda a, b: DynamicsModel.mean_rollout(model, a, b)):
        x0, a = f0.clone().requires_grad_(True), acts.clone().requires_grad_(True)
        states, var = rollout(x0, a)
        grads.append((states, var, *torch.autograd.grad((states * w_s).sum() + (var * w_v).sum(),
                                                       (x0, a))))
    # 7 steps, each the same prediction by two orders of the same ops; a step's rounding
    # (a sum over N = 59 points of terms up to |alpha| sf2, about 1e5 in output units:
    # reordered_sum gives 1.3e-9 a step) carried on through the rollout. Measured here:
    # at most 1.6e-12 apart (values and gradients); 1e-9 leaves a margin of 600
    for ours, ref in zip(*grads, strict=True):
        torch.testing.assert_close(ours, ref, rtol=1e-9, atol=1e-9)


@pytest.mark.parametrize("target", ["next", "delta"])
def test_far_from_its_data_the_gp_predicts_its_prior_mean(target):
    """The zero-mean prior on each RMS-scaled output: far from the data the prediction
    is ``x' = 0`` with the paper's targets and ``x' = x`` with delta targets (what
    ``benchmarks/prior_only.py`` scores as a model that has learnt nothing)."""
    sys, f, u, f_next = _data()
    model = _model(sys, target=target)
    model.fit(f, u, f_next)
    far = f[:5] + 1e3  # a thousand units from every training input on each state coordinate
    mean, _ = model.predict(far, u[:5])
    prior = far if target == "delta" else torch.zeros_like(far)
    # the cross-covariances to the data carry a factor exp(-d^2 / 2 l^2) per state
    # coordinate with d ~ 1e3 (the actions are not moved): far below double precision
    # unless every state lengthscale exceeds ~100
    torch.testing.assert_close(mean, prior, rtol=0, atol=1e-9)
