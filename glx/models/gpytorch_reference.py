"""The exact GP as a GPyTorch model: botorch's fitter, and the reference the tests check against.

Imported only when ``model.fitter=botorch`` is chosen, and by the tests and
benchmarks: importing gpytorch and botorch takes about half a second, and nothing
else in a run needs them at start-up.

Importing botorch changes gpytorch's global defaults (it turns the CG/Lanczos
approximations off and raises the Cholesky size limit), so every GPyTorch
computation here runs inside ``exact_settings``: results do not depend on what was
imported first.
"""

from __future__ import annotations

import logging
import warnings
from collections.abc import Sequence
from contextlib import contextmanager
from typing import TYPE_CHECKING

import gpytorch
import torch
from botorch.exceptions.warnings import OptimizationWarning
from botorch.fit import fit_gpytorch_mll
from botorch.optim.core import OptimizationResult
from botorch.optim.fit import fit_gpytorch_mll_scipy
from gpytorch.constraints import Interval
from gpytorch.kernels import RBFKernel, ScaleKernel
from gpytorch.likelihoods import GaussianLikelihood
from gpytorch.means import ZeroMean
from gpytorch.mlls import ExactMarginalLogLikelihood
from torch import Tensor

from glx.models.fitting import FitOutcome, FitStatus, Hyper
from glx.types import DTYPE

if TYPE_CHECKING:
    from glx.models.exact_gp import ExactGPModel

log = logging.getLogger(__name__)

#: ``(lengthscale, outputscale, noise)`` bounds, ``(low, high)`` each
Bounds = tuple[Sequence[float], Sequence[float], Sequence[float]]


@contextmanager
def exact_settings():
    """GPyTorch settings for exact, Cholesky-based inference.

    Set explicitly, because importing botorch changes gpytorch's global defaults
    (it turns the CG/Lanczos approximations off and raises the Cholesky size
    limit): results must not depend on import order. Without these settings, at
    N = 1200 gpytorch's predictive mean was off by 2.5e-2.
    """
    with gpytorch.settings.fast_computations(False, False, False), \
            gpytorch.settings.max_cholesky_size(10**7):
        yield


class BatchExactGP(gpytorch.models.ExactGP):
    """One exact GP per output as a batch: zero mean, SE-ARD kernel with signal variance."""

    def __init__(self, x: Tensor, y: Tensor, likelihood: GaussianLikelihood,
                 lengthscale_bounds: Sequence[float], outputscale_bounds: Sequence[float]):
        m, _, d = x.shape
        super().__init__(x, y, likelihood)
        batch = torch.Size([m])
        self.mean_module = ZeroMean(batch_shape=batch)
        self.covar_module = ScaleKernel(
            RBFKernel(ard_num_dims=d, batch_shape=batch,
                      lengthscale_constraint=Interval(*lengthscale_bounds)),
            batch_shape=batch, outputscale_constraint=Interval(*outputscale_bounds))

    def forward(self, x: Tensor) -> gpytorch.distributions.MultivariateNormal:
        return gpytorch.distributions.MultivariateNormal(self.mean_module(x),
                                                         self.covar_module(x))

    def transform_inputs(self, X: Tensor, input_transform=None) -> Tensor:  # noqa: N803
        # botorch's fitting loop calls this on any model; a plain ExactGP has none.
        return X


def gpytorch_model(z: Tensor, ys: Tensor, hyper: Hyper, bounds: Bounds) -> BatchExactGP:
    """The GPyTorch model of eq. 2 on ``(z, ys)`` with the given hyperparameters.

    Args:
        z: the GP's inputs, `N x D`; ys: its targets, `m x N` (scaled units).
        hyper: ``(lengthscale, outputscale, noise)``; bounds: their constraints.
    """
    m = ys.shape[0]
    lengthscale_bounds, outputscale_bounds, noise_bounds = bounds
    likelihood = GaussianLikelihood(batch_shape=torch.Size([m]),
                                    noise_constraint=Interval(*noise_bounds))
    gp = BatchExactGP(z.expand(m, *z.shape), ys, likelihood,
                      lengthscale_bounds, outputscale_bounds).to(DTYPE)
    lengthscale, outputscale, noise = hyper
    gp.covar_module.base_kernel.lengthscale = lengthscale[:, None, :]
    gp.covar_module.outputscale = outputscale
    likelihood.noise = noise[:, None]
    return gp


def model_bounds(model: ExactGPModel) -> Bounds:
    """An ``ExactGPModel``'s hyperparameter bounds, in ``gpytorch_model``'s order."""
    return model.lengthscale_bounds, model.outputscale_bounds, model.noise_bounds


def gp_data(model: ExactGPModel) -> tuple[Tensor, Tensor]:
    """A fitted model's training data as its GP sees them: inputs `N x D'`, targets `m x N`."""
    f, u, f_next = model.train_data
    z = model.input_transform(torch.cat([f, u], dim=-1))
    ys = model.gp_targets().contiguous()
    return z, ys


def fitted_gpytorch_model(model: ExactGPModel) -> BatchExactGP:
    """The GPyTorch twin of a fitted ``ExactGPModel`` (its data, its hyperparameters)."""
    return gpytorch_model(*gp_data(model), (model.lengthscale, model.outputscale, model.noise),
                          model_bounds(model))


def reference_posterior(model: ExactGPModel, f: Tensor, u: Tensor) -> tuple[Tensor, Tensor]:
    """GPyTorch's own posterior of a fitted model: latent mean and variance, scaled units.

    A slow path to test the fast predictor against (eqs. 5, 6).

    Args:
        model: a fitted ``ExactGPModel``.
        f: GP states, `B x d_f`; u: actions, `B x d_u`.

    Returns:
        ``(mean, var)``, `B x m` each, in the GP's scaled units (no noise).
    """
    gp = fitted_gpytorch_model(model)
    gp.eval()
    z = model.input_transform(torch.cat([f, u], dim=-1))
    m = len(model.outputscale)
    with torch.no_grad(), exact_settings(), gpytorch.settings.fast_pred_var(False):
        post = gp(z.expand(m, *z.shape))
        return post.mean.T, post.variance.T


def resolve_optimizer_warning(w: warnings.WarningMessage) -> bool:
    """Accept L-BFGS-B's stops (iteration limit, line search) as a finished fit.

    botorch otherwise treats a line-search stop as a failed attempt and restarts
    from the same point up to five times (we use no priors to resample); near an
    optimum with parameters at their bounds such stops are routine.
    """
    if issubclass(w.category, OptimizationWarning):
        log.debug("hyperparameter fit: %s", w.message)
        return True
    return False


#: botorch's ``OptimizationStatus`` names as scipy's L-BFGS-B ``warnflag``s
_WARNFLAG = {"SUCCESS": 0, "STOPPED": 1}


def status(result: OptimizationResult) -> FitStatus:
    """The ``FitStatus`` of botorch's scipy fit."""
    return FitStatus.from_lbfgsb(_WARNFLAG.get(result.status.name, 2), result.message)


def read_hyperparameters(gp: BatchExactGP) -> Hyper:
    """``(lengthscale m x D, outputscale m, noise m)`` of a GPyTorch model, detached."""
    m = gp.covar_module.outputscale.shape[0]
    return (gp.covar_module.base_kernel.lengthscale.detach()[:, 0, :].clone(),
            gp.covar_module.outputscale.detach().clone(),
            gp.likelihood.noise.detach().reshape(m).clone())


def fit_botorch(z: Tensor, ys: Tensor, initial: Hyper, bounds: Bounds, *,
                maxiter: int) -> tuple[Hyper, FitOutcome]:
    """Eq. 3 by botorch's ``fit_gpytorch_mll`` from ``initial``, all outputs as one problem.

    Args:
        z: the GP's inputs, `N x D`; ys: its targets, `m x N` (scaled units).
        initial: the start; bounds: the hyperparameters' constraints.
        maxiter: L-BFGS-B iterations.
    """
    gp = gpytorch_model(z, ys, initial, bounds)
    mll = ExactMarginalLogLikelihood(gp.likelihood, gp)
    outcome: dict[str, OptimizationResult] = {}

    def optimizer(mll, **kwargs):  # botorch's scipy fit, keeping its result
        outcome["result"] = fit_gpytorch_mll_scipy(mll, **kwargs)
        return outcome["result"]

    with exact_settings():
        fit_gpytorch_mll(mll, optimizer=optimizer, warning_handler=resolve_optimizer_warning,
                         optimizer_kwargs={"options": {"maxiter": maxiter}})
    result = outcome["result"]
    return read_hyperparameters(gp), FitOutcome(status(result), result.message,
                                                int(result.step))
