"""The ``DynamicsModel`` base: a probabilistic one-step model in GP-state coordinates."""

from __future__ import annotations

from abc import ABC, abstractmethod
from pathlib import Path

import torch
from torch import Tensor


class DynamicsModel(ABC):
    """One-step model ``f(x_t, u_t) -> x_{t+1}`` in GP-state coordinates (paper §II.A).

    Contract: ``fit`` on transitions, then ``predict`` the next GP state of a batch
    of GP states and actions, differentiably with respect to both (planning shoots
    through ``predict``). Variances are per output dimension (independent outputs,
    eq. 7).
    """

    #: GP-state dimensions left out of the model's input (invariant dimensions).
    ignored_inputs: tuple[int, ...] = ()

    @abstractmethod
    def fit(self, f: Tensor, u: Tensor, f_next: Tensor) -> None:
        """Fit on transitions: GP states `N x d_f`, actions `N x d_u`, next `N x d_f`."""

    @abstractmethod
    def predict(self, f: Tensor, u: Tensor) -> tuple[Tensor, Tensor]:
        """Predictive mean and variance of the next GP state.

        Args:
            f: GP states, `... x d_f`.
            u: actions, `... x d_u`.

        Returns:
            ``(mean, var)``, each `... x d_f`; ``var`` is the variance of an
            observation of the next state (eq. 6 with the kernel of eq. 2, so it
            includes the noise variance).
        """

    @abstractmethod
    def save(self, path: str | Path) -> None:
        """Write the fitted model so that ``load`` rebuilds it predicting identically."""

    @property
    @abstractmethod
    def n_train(self) -> int:
        """Number of training transitions of the last fit."""


def model_kwargs(system) -> dict:
    """The sizes a model learns only from its system, as constructor keywords.

    ``input_low``/``input_high``: fixed bounds of the GP input ``(GP state, action)``;
    ``d_f``: GP-state size; ``invariant_dims``: indices of the system's invariant
    GP-state dimensions. Passed by ``run.build`` to ``instantiate(cfg.model, ...)``.
    """
    lo, hi = system.feature_bounds()
    return {"input_low": torch.cat([lo, system.u_min]).tolist(),
            "input_high": torch.cat([hi, system.u_max]).tolist(), "d_f": system.d_f,
            "invariant_dims": [system.feature_names.index(n)
                               for n in system.invariant_features]}
