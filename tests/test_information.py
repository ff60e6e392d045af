"""Joint posterior covariances and the information objectives against independent formulas.

The covariance is held to GPyTorch's full posterior covariance; the log-determinant
and the mutual information to entropies of ``torch.distributions`` Gaussians built
from that covariance: I(y; f) = H(y) - H(y | f) and I(y; g) = H(y) + H(g) - H(y, g).
"""

from __future__ import annotations

import gpytorch
import pytest
import torch
from tolerances import reordered_sum
from torch.distributions import MultivariateNormal

from glx.build import model_kwargs
from glx.models import ExactGPModel
from glx.models.gpytorch_reference import exact_settings, fitted_gpytorch_model
from glx.planning.objectives import ReferenceSet, mutual_information, trajectory_information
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


def _gpytorch_covariance(model, f, u):
    """GPyTorch's posterior covariance of the latent outputs, in output units, m x P x P."""
    gp = fitted_gpytorch_model(model)
    gp.eval()
    z = model.input_transform(torch.cat([f, u], dim=-1))
    with torch.no_grad(), exact_settings(), gpytorch.settings.fast_pred_var(False):
        cov = gp(z.expand(len(model.outputscale), *z.shape)).covariance_matrix
    return cov * (model.y_scale**2)[:, None, None]


def test_covariance_matches_gpytorch_and_the_predictive_variance(fitted):
    system, model, gen = fitted
    f = system.features(system.sample_states(9, gen))
    u = system.sample_actions(9, gen)
    pts = model.covariance_points(f, u)
    cov = model.covariance(pts, pts)
    torch.testing.assert_close(cov, _gpytorch_covariance(model, f, u), rtol=0, atol=1e-8)
    _, var = model.predict(f, u)  # the diagonal plus the noise is eq. 6's variance
    # eq. 6's variance by two orders of the same products: a sum over the N = 60 training
    # points of terms up to the signal variance (in output units)
    signal = float((model.outputscale * model.y_scale**2).max())
    torch.testing.assert_close(cov.diagonal(dim1=-2, dim2=-1).T + model.noise_variance(), var,
                               rtol=0, atol=reordered_sum(60, 60 * signal))


def _rollout_inputs(model, f0, actions, start):
    states, _ = model.mean_rollout(f0, actions, variance=False)
    return states[:, start:-1], actions[:, start:]


@pytest.mark.parametrize("start", [0, 3])
def test_logdet_is_the_mutual_information_of_observations_and_the_gp(fitted, start):
    system, model, gen = fitted
    f0 = system.features(system.x0).expand(2, -1)
    actions = system.sample_actions(16, gen).reshape(2, 8, -1)
    value = trajectory_information(model, f0, actions, start=start)
    zf, zu = _rollout_inputs(model, f0, actions, start)
    noise = model.noise_variance()
    for b in range(2):
        cov = _gpytorch_covariance(model, zf[b], zu[b])
        expected = 0.0
        for j in range(len(noise)):
            eye = torch.eye(cov.shape[-1], dtype=D)
            h_y = MultivariateNormal(torch.zeros(len(eye), dtype=D), cov[j] + noise[j] * eye)
            h_noise = MultivariateNormal(torch.zeros(len(eye), dtype=D), noise[j] * eye)
            expected += float(h_y.entropy() - h_noise.entropy())
        assert float(value[b]) == pytest.approx(expected, rel=1e-7)


def test_mutual_information_with_a_reference_set_from_the_joint_gaussian(fitted):
    system, model, gen = fitted
    fr = system.features(system.sample_states(12, gen))
    ur = system.sample_actions(12, gen)
    reference = ReferenceSet.build(model, fr, ur)
    f0 = system.features(system.x0).expand(2, -1)
    actions = system.sample_actions(12, gen).reshape(2, 6, -1)
    value = mutual_information(model, f0, actions, reference)
    zf, zu = _rollout_inputs(model, f0, actions, 0)
    noise = model.noise_variance()
    for b in range(2):
        joint = _gpytorch_covariance(model, torch.cat([zf[b], fr]), torch.cat([zu[b], ur]))
        t = zf.shape[1]
        expected = 0.0
        for j in range(len(noise)):
            c = joint[j].clone()
            c[:t, :t] += noise[j] * torch.eye(t, dtype=D)  # observations y_tau
            c[t:, t:] += ReferenceSet.JITTER * c[t:, t:].diagonal().mean() * torch.eye(
                len(fr), dtype=D)  # the reference set's jitter, as glx adds it
            h = [MultivariateNormal(torch.zeros(len(m), dtype=D), m).entropy()
                 for m in (c[:t, :t], c[t:, t:], c)]
            expected += float(h[0] + h[1] - h[2])
        assert float(value[b]) == pytest.approx(expected, rel=1e-6)
    # information is never negative, and a reference set on the trajectory itself
    # tells about as much as the trajectory's own log-determinant
    assert bool((value > 0).all())
    same = ReferenceSet.build(model, zf[0], zu[0])
    assert float(mutual_information(model, f0[:1], actions[:1], same)) == pytest.approx(
        float(trajectory_information(model, f0[:1], actions[:1])), rel=1e-3)


def test_the_objectives_have_exact_gradients(fitted):
    system, model, gen = fitted
    f0 = system.features(system.x0).expand(1, -1)
    reference = ReferenceSet.build(model, system.features(system.sample_states(10, gen)),
                                   system.sample_actions(10, gen))
    a0 = system.sample_actions(5, gen).reshape(1, 5, -1)
    for fn in (lambda a: trajectory_information(model, f0, a),
               lambda a: mutual_information(model, f0, a, reference)):
        a = a0.clone().requires_grad_(True)
        (grad,) = torch.autograd.grad(fn(a).sum(), a)

        def fd(k: int, eps: float, fn=fn) -> float:  # five-point stencil: truncation ~eps^4
            d = torch.zeros_like(a0)
            d[0, k, 0] = eps
            return float((8 * (fn(a0 + d) - fn(a0 - d))
                          - (fn(a0 + 2 * d) - fn(a0 - 2 * d))) / (12 * eps))

        for k in range(5):
            # the stencil's own error, measured: the log-determinants of near-singular
            # covariances (noise at its 1e-6 floor) round at ~1e-10, which the stencil
            # divides by eps (5.7e-8 seen on a CI machine, two threads); the two step
            # sizes differ by about that much, a wrong gradient by far more
            fine, coarse = fd(k, 1e-3), fd(k, 2e-3)
            tol = 1e-4 * abs(fine) + 10 * abs(fine - coarse) + 1e-12
            assert abs(float(grad[0, k, 0]) - fine) <= tol, (k, float(grad[0, k, 0]), fine, coarse)
