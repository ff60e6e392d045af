"""Exact independent-output GP dynamics model (paper §II.A, eqs. 2-6)."""

from __future__ import annotations

import copy
from collections.abc import Sequence
from typing import Any

import torch
from torch import Tensor

from glx.models.base import DynamicsModel
from glx.models.conditioning import extended
from glx.models.fitting import FitOutcome, FitStatus, Hyper, fit_report, fit_with_fallback
from glx.models.mll import FitResult, maximise_mll
from glx.models.predictor import CovariancePoints, ExactPredictor
from glx.models.transforms import BoundsInputTransform, RmsOutcomeTransform, Targets
from glx.types import DTYPE

FITTERS = ("batched", "botorch")
#: ``(lengthscale m x D, outputscale m, noise m)`` in the GP's scaled units


class ExactGPModel(DynamicsModel):
    """Independent exact GPs, one per GP-state dimension (paper §II.A).

    Zero mean, squared-exponential ARD kernel with signal variance plus Gaussian
    noise (eq. 2); hyperparameters maximise the exact marginal log likelihood
    (eq. 3) with L-BFGS-B, by default one problem per output from several starts
    (``glx.models.mll``), or with ``fitter="botorch"`` by botorch's
    ``fit_gpytorch_mll`` on the equivalent GPyTorch model
    (``glx.models.gpytorch_reference``); float64 throughout. Prediction goes
    through an ``ExactPredictor`` built once per fit.

    Scaling (documented in docs/decisions.md), held as the public transforms
    ``input_transform``, ``outcome_transform`` and ``targets``
    (``glx.models.transforms``): inputs are mapped to ``[-1, 1]`` with fixed
    bounds (the GP state over the evaluation box and the action bounds), never
    bounds learned from the growing data; each output is divided by its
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
        fitter: ``"batched"`` (glx's per-output fit) or ``"botorch"``.
        fit_starts: starts per output of the batched fit (see ``fit``).
        fit_warm_above: past this many training points a refit starts from the
            previous fit's values alone (``None``: never); the O(N^3) evaluations
            of the other starts then cost more than they have been seen to gain.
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
        fit_warm_above: int | None = None,
    ) -> None:
        super().__init__(input_low=input_low, input_high=input_high, d_f=d_f,
                         invariant_dims=invariant_dims)
        self.drop_invariant = bool(drop_invariant)
        self.ignored_inputs = self.invariant_dims if self.drop_invariant else ()
        #: what each output learns (``x_{t+1}`` or a difference), raw transitions to targets
        self.targets = Targets(target, self.d_f, delta_dims=self.ignored_inputs)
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
        if fit_warm_above is not None and (isinstance(fit_warm_above, bool)
                                           or not isinstance(fit_warm_above, int)
                                           or fit_warm_above < 0):
            raise ValueError(f"model.fit_warm_above must be null or an integer >= 0, got "
                             f"{fit_warm_above!r}")
        self.fit_warm_above = fit_warm_above
        self.lengthscale_bounds = tuple(float(v) for v in lengthscale_bounds)
        self.outputscale_bounds = tuple(float(v) for v in outputscale_bounds)
        self.noise_bounds = tuple(float(v) for v in noise_bounds)
        self.fit_maxiter = int(fit_maxiter)
        #: raw inputs ``cat([f, u], -1)`` to the GP's inputs in ``[-1, 1]``
        self.input_transform = BoundsInputTransform(self.input_low, self.input_high,
                                                    ignored=self.ignored_inputs)
        # set by fit (or from_state)
        #: targets to the GP's units, fitted on each training set
        self.outcome_transform: RmsOutcomeTransform | None = None
        self._data: tuple[Tensor, Tensor, Tensor] | None = None
        self.lengthscale: Tensor | None = None
        self.outputscale: Tensor | None = None
        self.noise: Tensor | None = None
        self.predictor: ExactPredictor | None = None

    # ------------------------------------------------------------------ data
    @property
    def train_data(self) -> tuple[Tensor, Tensor, Tensor]:
        """The transitions of the last fit: GP states `N x d_f`, actions `N x d_u`, next `N x d_f`.

        Read-only (the predictor's factors are built from them); ``fit`` replaces them.
        """
        self._require_fit("train_data")
        return self._data

    @property
    def n_train(self) -> int:
        return 0 if self._data is None else int(self._data[0].shape[0])

    @property
    def target(self) -> str:
        """``"next"`` or ``"delta"``, as constructed (``targets.target``)."""
        return self.targets.target

    @property
    def y_scale(self) -> Tensor | None:
        """The outputs' divisors of the last fit, `d_f` (``outcome_transform.scale``)."""
        return None if self.outcome_transform is None else self.outcome_transform.scale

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
        if even that fails (``glx.models.fitting``).

        Returns:
            ``status`` (a ``FitStatus`` value: ``converged``; ``maxiter``;
            ``line_search``: L-BFGS-B stopped in its line search, routine near
            bounds, the result is used; ``stopped``: another L-BFGS-B stop, the
            result is used; ``failed``: the fitter raised and the ``fallback``
            hyperparameters are used), ``message``, ``iterations`` (of the slowest
            output), ``fallback`` (``None``, ``previous`` or ``initial``), for the
            batched fitter ``best_start`` (per output: 0 initial, 1 previous, then
            random), ``mll`` (eq. 3 summed over outputs, in scaled units, at the
            hyperparameters in use), ``jitter`` and ``hyperparameters``.
        """
        f, u, f_next = (t.to(DTYPE) for t in (f, u, f_next))
        z = self.input_transform(torch.cat([f, u], dim=-1))
        y = self.targets.to_targets(f, f_next)
        outcome_transform = RmsOutcomeTransform.fit(y)
        ys = outcome_transform(y).T.contiguous()  # m x N
        initial, previous = self._start_states(ys.shape[0], z.shape[-1])

        def run() -> tuple[Any, FitOutcome]:
            if self.fitter == "botorch":  # imported here: gpytorch and botorch are slow
                from glx.models.gpytorch_reference import fit_botorch, model_bounds
                return fit_botorch(z, ys, initial, model_bounds(self), maxiter=self.fit_maxiter)
            return self._fit_batched(z, ys, initial, previous)

        def apply(state: Any) -> None:
            self._data, self.outcome_transform = (f, u, f_next), outcome_transform
            self._set_hyperparameters(state)

        outcome, fallback = fit_with_fallback(run, apply, initial=initial, previous=previous,
                                              n_train=len(f))
        return fit_report(outcome, fallback, mll=float(self.predictor.log_likelihood.sum()),
                          jitter=self.predictor.jitter, hyperparameters=self.hyperparameters())

    def _start_states(self, m: int, d: int) -> tuple[Hyper, Hyper | None]:
        """The fit's fixed initial hyperparameters and the previous fit's (``None`` at the
        first fit or where the input size changed), for ``m`` outputs and ``d`` inputs:
        what ``fit_with_fallback`` falls back to, in the form ``_set_hyperparameters``
        takes (the fitted state)."""
        previous = (None if self.lengthscale is None or self.lengthscale.shape != (m, d) else
                    (self.lengthscale, self.outputscale, self.noise))
        initial = (torch.ones(m, d, dtype=DTYPE).clamp(*self.lengthscale_bounds),
                   torch.ones(m, dtype=DTYPE).clamp(*self.outputscale_bounds),
                   torch.full((m,), 1e-4, dtype=DTYPE).clamp(*self.noise_bounds))
        return initial, previous

    def _fit_batched(self, z: Tensor, ys: Tensor, initial: Hyper,
                     previous: Hyper | None) -> tuple[Hyper, FitOutcome]:
        warm_only = (previous is not None and self.fit_warm_above is not None
                     and len(z) > self.fit_warm_above)
        if warm_only:  # past this size a fresh start has not paid (benchmarks/fit_starts.py)
            starts = [self._packed(previous)]
        else:
            starts = [self._packed(initial)] + ([self._packed(previous)]
                                                if previous is not None else [])
        bounds = self._packed_bounds(z.shape[-1])
        if not warm_only:
            starts += self._random_starts(len(z), ys.shape[0], bounds,
                                          self.fit_starts - len(starts))
        res = maximise_mll(z, ys, torch.stack(starts, dim=1), bounds, maxiter=self.fit_maxiter)
        labels = [1] if warm_only else list(range(len(starts)))  # 1: the previous fit's values
        return res.hyper, self._outcome(res, labels)

    @staticmethod
    def _random_starts(n: int, m: int, bounds: Tensor, count: int) -> list[Tensor]:
        """``count`` random starts per output, log-uniform in the inner part of the bounds.

        Wide enough for the long-length-scale, large-signal optima a start at 1 can miss
        (on 20 cart-pole data sets of 205 points, a range up to 10 left one fit 3.5e-4
        below botorch's eq. 3); seeded by the data size ``n``, so that a fit is a function
        of its data and the previous fit.
        """
        d = len(bounds) - 2
        gen = torch.Generator().manual_seed(int(n))
        inner = torch.tensor([[0.1, 30.0]] * d + [[0.1, 300.0], [1e-6, 1e-2]], dtype=DTYPE)
        lo = torch.maximum(inner[:, 0], bounds[:, 0]).log()
        hi = torch.minimum(inner[:, 1], bounds[:, 1]).log()
        return [(lo + (hi - lo) * torch.rand(m, d + 2, generator=gen, dtype=DTYPE)).exp()
                for _ in range(max(count, 0))]

    @staticmethod
    def _outcome(res: FitResult, labels: list[int], **extra: Any) -> FitOutcome:
        """A fit's outcome from its result; ``labels`` name the starts (``best_start``:
        0 the initial values, 1 the previous fit's, then random ones)."""
        return FitOutcome(FitStatus.overall(res.status), "; ".join(sorted(set(res.messages))),
                          max(res.iterations),
                          {"best_start": [labels[b] for b in res.best_start], **extra})

    @staticmethod
    def _packed(hyper: Hyper) -> Tensor:
        """Hyperparameters as one row per output, ``[lengthscales, outputscale, noise]``."""
        return torch.cat([hyper[0], hyper[1][:, None], hyper[2][:, None]], -1)

    def _packed_bounds(self, d: int) -> Tensor:
        """``(low, high)`` per entry of a ``_packed`` row with ``d`` length-scales."""
        return torch.tensor([self.lengthscale_bounds] * d + [self.outputscale_bounds,
                                                            self.noise_bounds], dtype=DTYPE)

    def gp_targets(self) -> Tensor:
        """The training targets as the GP sees them (next state or change, divided by the
        outputs' RMS), `m x N`."""
        f, _, f_next = self._data
        return self.outcome_transform(self.targets.to_targets(f, f_next)).T

    def _set_hyperparameters(self, hyper: Hyper) -> None:
        """Predict with ``hyper`` (``(lengthscale, outputscale, noise)``) on the fit's data:
        the predictor's factors are built from them."""
        f, u, _ = self._data
        y = self.gp_targets()
        self.lengthscale, self.outputscale, self.noise = hyper
        # The predictor takes raw (f, u): the [-1, 1] scaling and the dropped inputs
        # (infinite length-scale) are folded into its factors.
        self.predictor = ExactPredictor.build(
            torch.cat([f, u], -1), y, self.input_transform.full_lengthscale(self.lengthscale),
            self.outputscale, self.noise, input_scale=self.input_transform.scale,
            output_scale=self.outcome_transform.scale)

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
        mean = self.targets.to_next(f2, mean)
        if var is not None:
            var = (var + self.predictor.noise_var).reshape(*shape, -1)
        return mean.reshape(*shape, -1), var

    def mean_rollout(self, f0: Tensor, actions: Tensor,
                     variance: bool = True) -> tuple[Tensor, Tensor | None]:
        """``DynamicsModel.mean_rollout`` as one fused op (``ExactPredictor.mean_rollout``)."""
        self._require_fit("mean_rollout")
        states, var = self.predictor.mean_rollout(f0, actions, self.targets.weights, variance)
        return states, (var + self.predictor.noise_var if variance else None)

    def mean_rollout_jacobian(self, f0: Tensor, actions: Tensor) -> tuple[Tensor, Tensor]:
        """``DynamicsModel.mean_rollout_jacobian`` by forward mode through the predictor."""
        self._require_fit("mean_rollout_jacobian")
        with torch.no_grad():
            return self.predictor.mean_rollout_jacobian(f0, actions, self.targets.weights)

    def condition(self, f: Tensor, u: Tensor, f_next: Tensor) -> ExactGPModel:
        """``DynamicsModel.condition`` by a block update of the cached factors
        (``glx.models.conditioning.extended``); the outputs' scaling of the last fit is held."""
        self._require_fit("condition")
        f, u, f_next = (t.to(DTYPE) for t in (f, u, f_next))
        new = copy.copy(self)
        old = self._data
        new._data = tuple(torch.cat([a, b]) for a, b in zip(old, (f, u, f_next), strict=True))
        new.predictor = self._extended_predictor(torch.cat([f, u], -1), new.gp_targets())
        return new

    def _extended_predictor(self, z_new: Tensor, y: Tensor) -> ExactPredictor:
        return extended(self.predictor, z_new, y)

    def mean_jacobian(self, f: Tensor, u: Tensor) -> tuple[Tensor, Tensor, Tensor]:
        """``DynamicsModel.mean_jacobian`` in closed form, every point in one batched call
        (``ExactPredictor.mean_and_jacobian``)."""
        self._require_fit("mean_jacobian")
        d_f = f.shape[-1]
        with torch.no_grad():
            mean, jac = self.predictor.mean_and_jacobian(torch.cat([f, u], dim=-1))
            mean = self.targets.to_next(f, mean)
            df, du = jac[..., :d_f], jac[..., d_f:]
            delta = self.targets.weights
            if delta is not None:  # x_{t+1} = x_t + delta: the identity on those outputs
                df = df + torch.diag(delta)
        return mean, df, du

    def covariance_points(self, f: Tensor, u: Tensor) -> CovariancePoints:
        self._require_fit("covariance_points")
        return self.predictor.covariance_points(torch.cat([f, u], dim=-1))

    def covariance(self, a: CovariancePoints, b: CovariancePoints) -> Tensor:
        return self.predictor.covariance(a, b)

    def noise_variance(self) -> Tensor:
        self._require_fit("noise_variance")
        return self.predictor.noise_var

    def prior_variance(self) -> Tensor:
        self._require_fit("prior_variance")
        return self.predictor.outputscale * self.predictor.var_scale

    def target_spread(self) -> Tensor:
        self._require_fit("target_spread")
        f, _, f_next = self._data
        return self.targets.to_targets(f, f_next).std(0)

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
                       "fit_starts": self.fit_starts, "fit_warm_above": self.fit_warm_above},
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
        model.outcome_transform = RmsOutcomeTransform(hp["y_scale"])
        model._set_hyperparameters((hp["lengthscale"], hp["outputscale"], hp["noise"]))
        return model
