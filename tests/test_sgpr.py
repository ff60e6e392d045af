"""The sparse GP: Titsias' bound against a dense formula, M = N against the exact GP,
greedy variance selection against a brute-force pivoted Cholesky, persistence, and
every method and system on it."""

from __future__ import annotations

import math

import pytest
import torch
from conftest import CONF, compose_cfg, random_rollout
from test_contracts import _system_overrides
from tolerances import EPS, condition_number
from torch.distributions import MultivariateNormal

from glx.build import build, model_kwargs
from glx.models import DynamicsModel, ExactGPModel, SparseGPModel, mll, sgpr
from glx.models.sgpr import greedy_inducing, titsias_bound
from glx.systems import CartPole

D = torch.float64
METHODS = sorted(p.stem for p in (CONF / "method").glob("*.yaml"))
SYSTEMS = sorted(p.stem for p in (CONF / "system").glob("*.yaml"))


def _k(a, b, ls, sf2):
    return sf2 * torch.exp(-0.5 * (((a[:, None] - b[None]) / ls) ** 2).sum(-1))


def test_the_bound_is_titsias_collapsed_bound_written_densely():
    gen = torch.Generator().manual_seed(0)
    z = torch.rand(40, 3, generator=gen, dtype=D) * 2 - 1
    y = torch.sin(3 * z[:, 0]) + z[:, 1] * z[:, 2]
    ls, sf2, sn2 = torch.tensor([0.4, 0.7, 1.3], dtype=D), 1.6, 0.01
    idx = torch.tensor([[3, 7, 11, 19, 23, 31]])
    theta = torch.cat([ls, torch.tensor([sf2, sn2], dtype=D)]).log()[None]
    ours = float(titsias_bound(z, y[None], idx, theta)[0])
    zi = z[idx[0]]
    q = _k(z, zi, ls, sf2) @ torch.linalg.solve(_k(zi, zi, ls, sf2), _k(zi, z, ls, sf2))
    n = len(z)
    dense = (MultivariateNormal(torch.zeros(n, dtype=D), q + sn2 * torch.eye(n, dtype=D))
             .log_prob(y) - (n * sf2 - q.trace()) / (2 * sn2))
    assert ours == pytest.approx(float(dense), rel=1e-8)
    # with every input inducing, the bound is eq. 3
    full = torch.arange(n)[None]
    exact = MultivariateNormal(torch.zeros(n, dtype=D), _k(z, z, ls, sf2)
                               + sn2 * torch.eye(n, dtype=D)).log_prob(y)
    assert float(titsias_bound(z, y[None], full, theta)[0]) == pytest.approx(float(exact),
                                                                           rel=1e-7)


@pytest.mark.parametrize("n, m_points, log_noise", [(50, 12, -2.0), (120, 30, -9.0),
                                                     (60, 60, -12.0)])
def test_the_hand_written_gradient_is_autograds(n, m_points, log_noise, monkeypatch):
    """The fit's bound and gradient (by hand) against autograd through the bound the
    dense formula checks, on well and badly conditioned problems (M = N with a noise
    near its floor), and the same in chunks of one row as in one batch."""
    gen = torch.Generator().manual_seed(n)
    z = torch.rand(n, 4, generator=gen, dtype=D) * 2 - 1
    y = torch.stack([torch.sin(3 * z[:, 0]), z[:, 1] * z[:, 2], torch.cos(2 * z[:, 3])])
    ls = 0.6 * torch.exp(0.3 * torch.randn(3, 4, generator=gen, dtype=D))
    sf2 = torch.tensor([0.5, 1.0, 2.0], dtype=D)
    idx = greedy_inducing(z, ls, sf2, m_points)
    theta = torch.cat([ls, sf2[:, None], torch.full((3, 1), math.exp(log_noise), dtype=D)],
                      -1).log()
    leaf = theta.clone().requires_grad_(True)
    reference = titsias_bound(z, y, idx, leaf)
    (grad_ref,) = torch.autograd.grad(reference.sum(), leaf)
    bound, grad = sgpr.titsias_bound_and_grad(z, y, idx, theta)
    # The bound is a sum of terms far larger than itself (y'y / 2 s2 and N sf2 / 2 s2
    # against |F|: 3e5 times at the noise e^-12), each through K_ZZ's factor, whose
    # rounding grows with cond(K_ZZ)^(1/2): two orders of the computation (autograd's,
    # another chunking) agree to 8 eps cond^(1/2) times that ratio, relative. Measured
    # here at most 2.4e-10 in the third case (cond 1.3e4, a ratio near 1e7 on one output:
    # the bound allows 5e-7; 8e-15 and 3e-14 in the other two); another CPU's BLAS saw
    # 5.5e-11 between the chunked and the one-batch bound.
    *_, k_zz, _, _, jitter = sgpr._kernels(z, idx, theta)
    eye = torch.eye(idx.shape[1], dtype=D)
    kappa = condition_number(k_zz + jitter[:, None, None] * eye)
    sn2 = math.exp(log_noise)
    terms = 0.5 * (y * y).sum(-1) / sn2 + 0.5 * n * sf2 / sn2
    rel = 8 * EPS * math.sqrt(kappa) * float((terms / bound.abs()).max())
    torch.testing.assert_close(bound, reference.detach(), rtol=rel, atol=0.0)
    torch.testing.assert_close(grad, grad_ref, rtol=0, atol=rel * float(grad_ref.abs().max()))
    monkeypatch.setattr(sgpr, "CHUNK_BYTES", 1)
    chunked = sgpr.titsias_bound_and_grad(z, y, idx, theta)
    torch.testing.assert_close(chunked[0], bound, rtol=rel, atol=0.0)
    torch.testing.assert_close(chunked[1], grad, rtol=0, atol=rel * float(grad.abs().max()))


def test_greedy_selection_is_a_pivoted_cholesky():
    gen = torch.Generator().manual_seed(1)
    z = torch.rand(30, 2, generator=gen, dtype=D)
    ls, sf2 = torch.tensor([[0.3, 0.5]], dtype=D), torch.tensor([2.0], dtype=D)
    ours = greedy_inducing(z, ls, sf2, 8)[0].tolist()
    k = _k(z, z, ls[0], sf2[0])
    chosen = []
    for _ in range(8):  # brute force: the largest variance given the chosen so far
        if chosen:
            kc = k[chosen][:, chosen]
            resid = k.diagonal() - (k[:, chosen] @ torch.linalg.solve(kc, k[chosen])).diagonal()
        else:
            resid = k.diagonal().clone()
        resid[chosen] = -1
        chosen.append(int(resid.argmax()))
    assert ours == chosen and len(set(ours)) == 8


def _fitted_pair(noise=(1e-4, 0.1), n=100):
    system = CartPole()
    gen = torch.Generator().manual_seed(0)  # the test samples on from it
    actions = system.sample_actions(n, gen)
    f = system.features(system.rollout(actions))
    exact = ExactGPModel(**model_kwargs(system), noise_bounds=noise)
    sparse = SparseGPModel(**model_kwargs(system), noise_bounds=noise, n_inducing=n)
    exact.fit(f[:-1], actions, f[1:])
    sparse.fit(f[:-1], actions, f[1:])
    return system, exact, sparse, gen


def test_the_variational_predictor_with_every_input_inducing_is_the_exact_posterior():
    """``sparse_predictor`` with Z = X against the exact predictor: equal up to K_ZZ's
    jitter (1e-10 of the signal variance; the formulas converge to the exact posterior
    as it goes to zero), with a noise floor that keeps K well posed."""
    system, exact, _, gen = _fitted_pair(noise=(1e-3, 0.1))
    f, u, _ = exact.train_data
    tf = exact.input_transform
    pred = sgpr.sparse_predictor(
        torch.cat([f, u], -1), exact.gp_targets(), torch.arange(len(f)).expand(5, -1),
        tf.full_lengthscale(exact.lengthscale), exact.outputscale, exact.noise,
        input_scale=tf.scale, output_scale=exact.outcome_transform.scale,
        bound=torch.zeros(5, dtype=D))
    z = torch.cat([system.features(system.sample_states(30, gen)),
                   system.sample_actions(30, gen)], -1)
    for a, b in zip(exact.predictor(z), pred(z), strict=True):
        torch.testing.assert_close(b, a, rtol=1e-4, atol=1e-4)


def test_while_every_input_is_inducing_it_predicts_as_the_exact_gp():
    """N <= M: the sparse model is the exact GP, its predictor the exact one: the same
    operations, so the same numbers bit for bit."""
    system, exact, sparse, gen = _fitted_pair()
    assert type(sparse.predictor) is type(exact.predictor)
    x, u = system.features(system.sample_states(30, gen)), system.sample_actions(30, gen)
    for a, b in zip(exact.predict(x, u), sparse.predict(x, u), strict=True):
        assert torch.equal(a, b)
    states = [m.mean_rollout(x[:3], u[None, :4].expand(3, -1, -1))[0] for m in (exact, sparse)]
    assert torch.equal(*states)


def test_while_every_input_is_inducing_the_fit_is_the_exact_gps():
    _, exact, sparse, _ = _fitted_pair()
    for name in ("lengthscale", "outputscale", "noise"):
        assert torch.equal(getattr(sparse, name), getattr(exact, name)), name
    assert sparse.inducing.shape == (5, 100) and bool((sparse.inducing == torch.arange(100)).all())


def test_fewer_inducing_points_fit_predict_and_reload(tmp_path):
    system = CartPole()
    actions, f = random_rollout(system, 300, 2)
    model = SparseGPModel(**model_kwargs(system), n_inducing=40)
    report = model.fit(f[:-1], actions, f[1:])
    assert report["status"] != "failed" and math.isfinite(report["mll"])
    assert model.inducing.shape == (5, 40)
    mean, var = model.predict(f[:10], actions[:10])
    assert bool((var > 0).all()) and float((mean - f[1:11]).abs().max()) < 1.0
    model.save(tmp_path / "m.pt")
    loaded = DynamicsModel.load(tmp_path / "m.pt")
    assert isinstance(loaded, SparseGPModel)
    for a, b in zip(loaded.predict(f[:10], actions[:10]), (mean, var), strict=True):
        assert torch.equal(a, b)
    second = model.fit(f[:-1], actions, f[1:])  # a refit: the initial and the previous values
    assert set(second["best_start"]) <= {0, 1} and 1 in second["best_start"]
    assert second["iterations"] <= report["iterations"]


@pytest.mark.parametrize(("options", "n_starts"), [({}, 2), ({"fit_warm_above": 0}, 1),
                                                  ({"fit_starts": 1}, 1)])
def test_refit_starts_as_the_exact_gps(options, n_starts, monkeypatch):
    """fit_warm_above and fit_starts mean what they mean for the exact GP; best_start
    labels the starts alike (0 the initial values, 1 the previous fit)."""
    system = CartPole()
    actions, f = random_rollout(system, 120, 2)
    model = SparseGPModel(**{**model_kwargs(system), **options}, n_inducing=30)
    model.fit(f[:-1], actions, f[1:])
    seen = []
    original = mll.minimize_batched

    def counting(func, x0, *args, **kwargs):
        seen.append(len(x0))
        return original(func, x0, *args, **kwargs)

    monkeypatch.setattr(mll, "minimize_batched", counting)
    second = model.fit(f[:-1], actions, f[1:])
    assert seen == [5 * n_starts]
    assert set(second["best_start"]) <= ({1} if n_starts == 1 else {0, 1})


def test_the_jitter_on_k_zz_is_recorded():
    """Duplicated inducing inputs make K_ZZ singular: the escalated jitter is reported."""
    system = CartPole()
    actions, f = random_rollout(system, 40, 3)
    model = SparseGPModel(**model_kwargs(system), n_inducing=10)
    report = model.fit(f[:-1], actions, f[1:])
    assert report["jitter"] == pytest.approx(1e-10 * float(model.outputscale.max()))
    same = torch.zeros_like(model.inducing)  # every inducing input the same point
    model._set_hyperparameters(sgpr.SparseFit((model.lengthscale, model.outputscale,
                                               model.noise), same))
    assert model.predictor.jitter > 1e-9 * float(model.outputscale.min())


@pytest.mark.parametrize("method", METHODS)
def test_every_method_plans_with_the_sparse_gp(method):
    cfg = compose_cfg([f"method={method}", "model=sgpr", "model.n_inducing=6"])
    system, model, meth, _ = build(cfg)
    actions, f = random_rollout(system, 16, 0)
    model.fit(f[:-1], actions, f[1:])
    a = meth.propose(model, system, torch.Generator().manual_seed(1)).actions
    assert a.shape == (cfg.rollout_length, system.d_u) and bool(torch.isfinite(a).all())


@pytest.mark.parametrize("system_name", SYSTEMS)
def test_every_system_runs_with_the_sparse_gp(system_name, tmp_path):
    from glx.run import run

    cfg = compose_cfg([*_system_overrides(system_name, tmp_path), "model=sgpr",
                       "model.n_inducing=6", "method=iglob", "n_iter=1"])
    records = run(cfg, output_dir=tmp_path / "run")
    assert records[0].fit["n_inducing"] == 6 and math.isfinite(records[0].onestep_score)
    import glx

    assert isinstance(glx.load_run(tmp_path / "run").model, SparseGPModel)
