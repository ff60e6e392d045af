"""Exact independent-output GP dynamics model (paper §II.A, eqs. 2-6)."""

from __future__ import annotations

import logging
import warnings
from collections.abc import Sequence
from contextlib import contextmanager
from typing import Any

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

from glx.models.base import DynamicsModel
from glx.models.mll import maximise_mll
from glx.models.predictor import ExactPredictor
from glx.types import DTYPE

log = logging.getLogger(__name__)
TARGETS = ("next", "delta")
FITTERS = ("batched", "botorch")


def _resolve_optimizer_warning(w: warnings.WarningMessage) -> bool:
    """Accept L-BFGS-B's stops (iteration limit, line search) as a finished fit.

    botorch otherwise treats a line-search stop as a failed attempt and restarts
    from the same point up to five times (we use no priors to resample); near an
    optimum with parameters at their bounds such stops are routine.
    """
    if issubclass(w.category, OptimizationWarning):
        log.debug("hyperparameter fit: %s", w.message)
        return True
    return False


def _status(result: OptimizationResult) -> str:
    name = result.status.name
    if name == "SUCCESS":
        return "converged"
    if name == "STOPPED":
        return "maxiter"
    return "line_search" if "LNSRCH" in result.message else "stopped"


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


class _BatchExactGP(gpytorch.models.ExactGP):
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


class ExactGPModel(DynamicsModel):
    """Independent exact GPs, one per GP-state dimension (paper §II.A).

    Zero mean, squared-exponential ARD kernel with signal variance plus Gaussian
    noise (eq. 2); hyperparameters maximise the exact marginal log likelihood
    (eq. 3) with L-BFGS-B (botorch's ``fit_gpytorch_mll``); float64 throughout.
    Prediction goes through an ``ExactPredictor`` built once per fit.

    Scaling (documented in the README): inputs are mapped to ``[-1, 1]`` with
    fixed bounds (the GP state over the evaluation box and the action bounds),
    never bounds learned from the growing data; each output is divided by its
    root-mean-square over the training targets (no centring, so the prior mean
    stays zero as in the paper). Hyperparameter bounds in these units keep a fit
    on 41 points from degenerating: length-scales in ``lengthscale_bounds`` (the
    input box spans 2), signal variances in ``outputscale_bounds``, noise
    variances in ``noise_bounds`` (the simulators are noise free; the floor keeps
    the Cholesky factor well conditioned).

    Args:
        input_low, input_high, d_f, invariant_dims: from the system (see
            ``DynamicsModel``).
        target: ``"next"`` (predict ``x_{t+1}``, the paper) or ``"delta"``
            (predict ``x_{t+1} - x_t``).
        drop_invariant: leave the system's invariant GP-state dimensions out of
            the GP input (default: keep them, as the paper does). Their outputs
            are then always modelled as deltas, since ``y_{t+1}`` itself depends
            on ``y_t``.
        lengthscale_bounds, outputscale_bounds, noise_bounds: ``(low, high)``
            of each hyperparameter in the scaled units above.
        fit_maxiter: L-BFGS-B iterations of the hyperparameter fit.
    """

    def __init__(
        self,
        *,
        input_low: Sequence[float] | Tensor,
        input_high: Sequence[float] | Tensor,
        d_f: int,
        invariant_dims: Sequence[int] = (),
        target: str = "next",
        drop_invariant: bool = False,
        lengthscale_bounds: Sequence[float] = (0.05, 50.0),
        outputscale_bounds: Sequence[float] = (1e-3, 1e3),
        noise_bounds: Sequence[float] = (1e-6, 1e-1),
        fit_maxiter: int = 500,
        fitter: str = "batched",
        fit_starts: int = 3,
    ) -> None:
        super().__init__(input_low=input_low, input_high=input_high, d_f=d_f,
                         invariant_dims=invariant_dims)
        if target not in TARGETS:
            raise ValueError(f"model.target must be one of {TARGETS}, got {target!r}")
        for name, (lo, hi) in [("lengthscale_bounds", lengthscale_bounds),
                               ("outputscale_bounds", outputscale_bounds),
                               ("noise_bounds", noise_bounds)]:
            if not 0 < lo < hi:
                raise ValueError(f"model.{name} must satisfy 0 < low < high, got {[lo, hi]}")
        if int(fit_maxiter) < 1 or int(fit_starts) < 1:
            raise ValueError(f"model.fit_maxiter and model.fit_starts must be >= 1, got "
                             f"{fit_maxiter} and {fit_starts}")
        if fitter not in FITTERS:
            raise ValueError(f"model.fitter must be one of {FITTERS}, got {fitter!r}")
        self.fitter, self.fit_starts = fitter, int(fit_starts)
        self.target = target
        self.drop_invariant = bool(drop_invariant)
        self.ignored_inputs = self.invariant_dims if self.drop_invariant else ()
        self.lengthscale_bounds = tuple(float(v) for v in lengthscale_bounds)
        self.outputscale_bounds = tuple(float(v) for v in outputscale_bounds)
        self.noise_bounds = tuple(float(v) for v in noise_bounds)
        self.fit_maxiter = int(fit_maxiter)
        n_in = self.input_low.numel()
        self.input_idx = torch.tensor([i for i in range(n_in) if i not in self.ignored_inputs])
        self.delta_mask = torch.zeros(self.d_f, dtype=torch.bool)
        self.delta_mask[list(self.ignored_inputs)] = True
        if target == "delta":
            self.delta_mask[:] = True
        self._delta = self.delta_mask.to(DTYPE) if bool(self.delta_mask.any()) else None
        # set by fit (or from_state)
        self._data: tuple[Tensor, Tensor, Tensor] | None = None
        self.y_scale: Tensor | None = None
        self.lengthscale: Tensor | None = None
        self.outputscale: Tensor | None = None
        self.noise: Tensor | None = None
        self.predictor: ExactPredictor | None = None

    # ------------------------------------------------------------------ data
    def _inputs(self, f: Tensor, u: Tensor) -> Tensor:
        z = torch.cat([f, u], dim=-1)[..., self.input_idx]
        lo, hi = self.input_low[self.input_idx], self.input_high[self.input_idx]
        return 2 * (z - lo) / (hi - lo) - 1

    def _targets(self, f: Tensor, f_next: Tensor) -> Tensor:
        return torch.where(self.delta_mask, f_next - f, f_next)

    @property
    def n_train(self) -> int:
        return 0 if self._data is None else int(self._data[0].shape[0])

    def _require_fit(self, what: str) -> None:
        if self.predictor is None:
            raise RuntimeError(f"ExactGPModel.{what} called before fit")

    # ------------------------------------------------------------------- fit
    def fit(self, f: Tensor, u: Tensor, f_next: Tensor) -> dict[str, Any]:
        """Maximise eq. 3; report how it went.

        ``fitter="batched"`` (the default) maximises each output's eq. 3 as its own
        L-BFGS-B problem from ``fit_starts`` starts (the fixed initial values, the
        previous fit's values, then random ones) and keeps the best start per
        output (``glx.models.mll``). ``fitter="botorch"`` runs botorch's
        ``fit_gpytorch_mll`` on the GPyTorch model from the initial values, all
        outputs as one problem.

        A fit that raises keeps the run alive: the previous fit's hyperparameters
        are used (the initial ones at the first fit), and the report says so.
        Building the predictor escalates a diagonal jitter where the kernel matrix
        is not positive definite, and falls back to the previous hyperparameters
        if even that fails.

        Returns:
            ``status`` (``converged``; ``maxiter``; ``line_search``: L-BFGS-B stopped
            in its line search, routine near bounds, the result is used; ``stopped``:
            another L-BFGS-B stop, the result is used; ``failed``: the fit raised and
            the ``fallback`` hyperparameters are used), ``message``,
            ``iterations`` (of the slowest output), ``mll`` (eq. 3 summed over
            outputs, in scaled units, at the hyperparameters in use), ``fallback``
            (``None``, ``previous`` or ``initial``), ``jitter``,
            ``hyperparameters``, and for the batched fitter ``best_start`` (per
            output: 0 initial, 1 previous, then random).
        """
        f, u, f_next = (t.to(DTYPE) for t in (f, u, f_next))
        z = self._inputs(f, u)
        y = self._targets(f, f_next)
        y_scale = y.pow(2).mean(0).sqrt().clamp_min(1e-8)
        ys = (y / y_scale).T.contiguous()  # m x N
        m, d = ys.shape[0], z.shape[-1]
        previous = (None if self.lengthscale is None or self.lengthscale.shape != (m, d) else
                    (self.lengthscale, self.outputscale, self.noise))
        initial = (torch.ones(m, d, dtype=DTYPE).clamp(*self.lengthscale_bounds),
                   torch.ones(m, dtype=DTYPE).clamp(*self.outputscale_bounds),
                   torch.full((m,), 1e-4, dtype=DTYPE).clamp(*self.noise_bounds))
        report: dict[str, Any] = {"status": "converged", "message": "", "iterations": 0,
                                  "fallback": None}
        try:
            if self.fitter == "botorch":
                hyper, info = self._fit_botorch(z, ys, initial)
            else:
                hyper, info = self._fit_batched(z, ys, initial, previous)
            report.update(info)
        except Exception as err:  # keep the run alive, loudly
            fallback = "previous" if previous is not None else "initial"
            hyper = previous if previous is not None else initial
            report.update(status="failed", message=f"{type(err).__name__}: {err}",
                          fallback=fallback)
            log.warning("hyperparameter fit on N=%d failed (%s); using the %s "
                        "hyperparameters", len(f), report["message"], fallback)
        self._data, self.y_scale = (f, u, f_next), y_scale
        try:
            self._set_hyperparameters(*hyper)
        except torch.linalg.LinAlgError as err:
            if previous is None or hyper is previous:
                raise
            log.warning("fitted hyperparameters give no Cholesky factor even with jitter "
                        "(%s); using the previous fit's", err)
            report.update(status="failed", message=f"LinAlgError: {err}", fallback="previous")
            self._set_hyperparameters(*previous)
        report.update(mll=float(self.predictor.log_likelihood.sum()),
                      jitter=self.predictor.jitter, hyperparameters=self.hyperparameters())
        return report

    def _fit_batched(self, z: Tensor, ys: Tensor, initial: tuple[Tensor, Tensor, Tensor],
                     previous: tuple[Tensor, Tensor, Tensor] | None
                     ) -> tuple[tuple[Tensor, Tensor, Tensor], dict[str, Any]]:
        m, d = ys.shape[0], z.shape[-1]
        pack = lambda h: torch.cat([h[0], h[1][:, None], h[2][:, None]], -1)  # noqa: E731
        starts = [pack(initial)] + ([pack(previous)] if previous is not None else [])
        bounds = torch.tensor([self.lengthscale_bounds] * d + [self.outputscale_bounds,
                                                              self.noise_bounds], dtype=DTYPE)
        # random starts, log-uniform in the inner part of the bounds (wide enough for
        # the long-length-scale, large-signal optima a start at 1 can miss: on 20
        # cart-pole data sets of 205 points, a range up to 10 left one fit 3.5e-4
        # below botorch's eq. 3); seeded by the data size, so that a fit is a function
        # of its data and the previous fit
        gen = torch.Generator().manual_seed(int(len(z)))
        inner = torch.tensor([[0.1, 30.0]] * d + [[0.1, 300.0], [1e-6, 1e-2]], dtype=DTYPE)
        lo = torch.maximum(inner[:, 0], bounds[:, 0]).log()
        hi = torch.minimum(inner[:, 1], bounds[:, 1]).log()
        while len(starts) < self.fit_starts:
            starts.append((lo + (hi - lo) * torch.rand(m, d + 2, generator=gen,
                                                      dtype=DTYPE)).exp())
        res = maximise_mll(z, ys, torch.stack(starts, dim=1), bounds, maxiter=self.fit_maxiter)
        if not bool(torch.isfinite(res.mll).all()):
            raise RuntimeError("no start gave a positive-definite kernel matrix for outputs "
                               f"{(~torch.isfinite(res.mll)).nonzero().flatten().tolist()}")
        status = ("converged" if all(s == 0 for s in res.status) else
                  "maxiter" if any(s == 1 for s in res.status) else
                  "line_search" if any("LNSRCH" in msg for msg in res.messages) else "stopped")
        info = {"status": status, "message": "; ".join(sorted(set(res.messages))),
                "iterations": max(res.iterations), "best_start": res.best_start}
        return (res.lengthscale, res.outputscale, res.noise), info

    def _gpytorch_model(self, z: Tensor, ys: Tensor,
                        hyper: tuple[Tensor, Tensor, Tensor]) -> _BatchExactGP:
        """The GPyTorch model of eq. 2 on ``(z, ys)`` with the given hyperparameters."""
        m = ys.shape[0]
        likelihood = GaussianLikelihood(batch_shape=torch.Size([m]),
                                        noise_constraint=Interval(*self.noise_bounds))
        gp = _BatchExactGP(z.expand(m, *z.shape), ys, likelihood,
                           self.lengthscale_bounds, self.outputscale_bounds).to(DTYPE)
        lengthscale, outputscale, noise = hyper
        gp.covar_module.base_kernel.lengthscale = lengthscale[:, None, :]
        gp.covar_module.outputscale = outputscale
        likelihood.noise = noise[:, None]
        return gp

    def _fit_botorch(self, z: Tensor, ys: Tensor, initial: tuple[Tensor, Tensor, Tensor]
                     ) -> tuple[tuple[Tensor, Tensor, Tensor], dict[str, Any]]:
        gp = self._gpytorch_model(z, ys, initial)
        mll = ExactMarginalLogLikelihood(gp.likelihood, gp)
        outcome: dict[str, OptimizationResult] = {}

        def optimizer(mll, **kwargs):  # botorch's scipy fit, keeping its result
            outcome["result"] = fit_gpytorch_mll_scipy(mll, **kwargs)
            return outcome["result"]

        with exact_settings():
            fit_gpytorch_mll(mll, optimizer=optimizer, warning_handler=_resolve_optimizer_warning,
                             optimizer_kwargs={"options": {"maxiter": self.fit_maxiter}})
        result = outcome["result"]
        return self._read_hyperparameters(gp, ys.shape[0]), {
            "status": _status(result), "message": result.message,
            "iterations": int(result.step)}

    @staticmethod
    def _read_hyperparameters(gp: _BatchExactGP, m: int) -> tuple[Tensor, Tensor, Tensor]:
        return (gp.covar_module.base_kernel.lengthscale.detach()[:, 0, :].clone(),
                gp.covar_module.outputscale.detach().clone(),
                gp.likelihood.noise.detach().reshape(m).clone())

    def _set_hyperparameters(self, lengthscale: Tensor, outputscale: Tensor,
                             noise: Tensor) -> None:
        f, u, f_next = self._data
        y = (self._targets(f, f_next) / self.y_scale).T
        self.lengthscale, self.outputscale, self.noise = lengthscale, outputscale, noise
        # The predictor takes raw (f, u): the [-1, 1] scaling and the dropped inputs
        # (infinite length-scale) are folded into its factors.
        full = torch.full((len(outputscale), self.input_low.numel()), float("inf"), dtype=DTYPE)
        full[:, self.input_idx] = lengthscale
        self.predictor = ExactPredictor.build(
            torch.cat([f, u], -1), y, full, outputscale, noise,
            input_scale=2 / (self.input_high - self.input_low), output_scale=self.y_scale)

    # --------------------------------------------------------------- predict
    def predict(self, f: Tensor, u: Tensor) -> tuple[Tensor, Tensor]:
        return self._predict(f, u, variance=True)

    def predict_mean(self, f: Tensor, u: Tensor) -> Tensor:
        return self._predict(f, u, variance=False)[0]

    def _predict(self, f: Tensor, u: Tensor, variance: bool) -> tuple[Tensor, Tensor | None]:
        self._require_fit("predict")
        shape = f.shape[:-1]
        f2 = f.reshape(-1, f.shape[-1])
        mean, var = self.predictor(torch.cat([f2, u.reshape(-1, u.shape[-1])], -1), variance)
        if self._delta is not None:
            mean = mean + f2 * self._delta
        if var is not None:
            var = (var + self.predictor.noise_var).reshape(*shape, -1)
        return mean.reshape(*shape, -1), var

    def mean_rollout(self, f0: Tensor, actions: Tensor,
                     variance: bool = True) -> tuple[Tensor, Tensor | None]:
        """``DynamicsModel.mean_rollout`` as one fused op (``ExactPredictor.mean_rollout``)."""
        self._require_fit("mean_rollout")
        states, var = self.predictor.mean_rollout(f0, actions, self._delta, variance)
        return states, (var + self.predictor.noise_var if variance else None)

    def hyperparameters(self) -> dict[str, list]:
        """Fitted hyperparameters in the model's scaled units, per output."""
        self._require_fit("hyperparameters")
        return {"lengthscale": self.lengthscale.tolist(),
                "outputscale": self.outputscale.tolist(),
                "noise": self.noise.tolist(), "y_scale": self.y_scale.tolist()}

    # ---------------------------------------------------------- persistence
    def state(self) -> dict[str, Any]:
        self._require_fit("state")
        f, u, f_next = self._data
        return {
            "config": {"input_low": self.input_low, "input_high": self.input_high,
                       "d_f": self.d_f, "target": self.target,
                       "drop_invariant": self.drop_invariant,
                       "invariant_dims": list(self.invariant_dims),
                       "lengthscale_bounds": list(self.lengthscale_bounds),
                       "outputscale_bounds": list(self.outputscale_bounds),
                       "noise_bounds": list(self.noise_bounds),
                       "fit_maxiter": self.fit_maxiter, "fitter": self.fitter,
                       "fit_starts": self.fit_starts},
            "data": {"f": f, "u": u, "f_next": f_next},
            "hyperparameters": {"lengthscale": self.lengthscale,
                                "outputscale": self.outputscale, "noise": self.noise,
                                "y_scale": self.y_scale},
        }

    @classmethod
    def from_state(cls, state: dict[str, Any]) -> ExactGPModel:
        model = cls(**state["config"])
        data = state["data"]
        model._data = (data["f"], data["u"], data["f_next"])
        hp = state["hyperparameters"]
        model.y_scale = hp["y_scale"]
        model._set_hyperparameters(hp["lengthscale"], hp["outputscale"], hp["noise"])
        return model

    def reference_posterior(self, f: Tensor, u: Tensor) -> tuple[Tensor, Tensor]:
        """GPyTorch's own posterior (latent mean, latent variance) in scaled units.

        A slow path kept for testing the fast predictor against; `B x m` each.
        """
        self._require_fit("reference_posterior")
        tf, tu, tf_next = self._data
        ys = (self._targets(tf, tf_next) / self.y_scale).T.contiguous()
        gp = self._gpytorch_model(self._inputs(tf, tu), ys,
                                  (self.lengthscale, self.outputscale, self.noise))
        gp.eval()
        z = self._inputs(f, u)
        with torch.no_grad(), exact_settings(), gpytorch.settings.fast_pred_var(False):
            post = gp(z.expand(ys.shape[0], *z.shape))
            return post.mean.T, post.variance.T
