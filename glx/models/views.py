"""A fitted model seen with a planning noise floor: the variance objectives' resolution.

The fitted noise variances sit at their lower bound (1e-6 in the GP's units) on noise-free
simulators, a floor that exists for the Cholesky factor; every entropy-type objective then
pays ``1/2 log(sigma^2 / 1e-6)`` per point, so refining a known region scores almost as
well as exploring a new one. ``NoiseFloor`` raises each output's noise, for planning only,
to ``max(sigma_n,j^2, (eps s_j)^2)`` with ``s_j`` the output's spread over the training
targets (``DynamicsModel.target_spread``): a resolution below which the model counts as
known. The fit, the evaluation and the records see the model itself; a closed-loop
re-plan sees the floor of the conditioned model (``glx.execution`` conditions the model,
then takes the method's ``planning_model`` of it).
"""

from __future__ import annotations

from typing import Any

from torch import Tensor

from glx.models.base import DynamicsModel, gaussian_entropy


class NoiseFloor:
    """``model`` with its observation noise raised to ``floor`` (per output, `d_f`) where it
    is lower: predictive variances and the noise gain the difference; everything else
    (means, latent covariances, Jacobians, the data) is the model's own, by delegation."""

    def __init__(self, model: DynamicsModel, floor: Tensor) -> None:
        self.model = model
        self.extra = (floor - model.noise_variance()).clamp_min(0.0)

    @classmethod
    def of(cls, model: DynamicsModel, eps: float) -> DynamicsModel | NoiseFloor:
        """``model`` with the floor ``(eps s_j)^2`` (``model`` itself where ``eps`` is 0)."""
        return model if not eps else cls(model, (eps * model.target_spread()) ** 2)

    def __getattr__(self, name: str) -> Any:  # everything else is the model's
        return getattr(self.__dict__["model"], name)

    def entropy(self, f: Tensor, u: Tensor) -> Tensor:
        return gaussian_entropy(self.predict(f, u)[1])

    def predict(self, f: Tensor, u: Tensor) -> tuple[Tensor, Tensor]:
        mean, var = self.model.predict(f, u)
        return mean, var + self.extra

    def predict_mean(self, f: Tensor, u: Tensor) -> Tensor:
        return self.model.predict_mean(f, u)

    def mean_rollout(self, f0: Tensor, actions: Tensor,
                     variance: bool = True) -> tuple[Tensor, Tensor | None]:
        states, var = self.model.mean_rollout(f0, actions, variance)
        return states, (var + self.extra if var is not None else None)

    def noise_variance(self) -> Tensor:
        return self.model.noise_variance() + self.extra
