"""The ``DynamicsModel`` base: a probabilistic one-step model in GP-state coordinates."""

from __future__ import annotations

import importlib
import math
from abc import ABC, abstractmethod
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import torch
from torch import Tensor

from glx.io import atomic_write
from glx.types import as_tensor


def gaussian_entropy(var: Tensor) -> Tensor:
    """Differential entropy of independent Gaussians (eq. 8).

    ``H = d/2 ln(2 pi e) + 1/2 sum_i ln var_i``; for one dimension this is eq. 10's
    ``1/2 (1 + ln(2 pi var))``.

    Args:
        var: variances, `... x d`.

    Returns:
        `...`.
    """
    d = var.shape[-1]
    return 0.5 * d * math.log(2 * math.pi * math.e) + 0.5 * var.log().sum(-1)


class DynamicsModel(ABC):
    """One-step model ``f(x_t, u_t) -> x_{t+1}`` in GP-state coordinates (paper §II.A).

    **What a model receives.** The run builds a model as
    ``instantiate(cfg.model, **glx.build.model_kwargs(system))``: the keys of its
    own config (``conf/model/<name>.yaml``) plus the sizes only the system knows,
    which this base class's constructor takes and checks:

    * ``input_low``, ``input_high``: fixed bounds of the GP input ``(GP state,
      action)``, `d_f + d_u` each (the GP state over the evaluation box, the action
      bounds), for scaling inputs with bounds that do not move as data grow;
    * ``d_f``: the GP-state size;
    * ``invariant_dims``: GP-state dimensions the dynamics do not depend on (a
      model may leave them out of its input and says so in ``ignored_inputs``).

    **What it does.** ``fit`` on transitions, then ``predict`` the next GP state of
    a batch of GP states and actions, differentiably with respect to both
    (planning shoots through ``predict``). Variances are per output dimension
    (independent outputs, eq. 7) and are those of an *observation* (eq. 6 with
    eq. 2's noise term).

    **Persistence.** ``state`` returns everything needed to rebuild the fitted
    model as tensors, lists and strings (loadable with ``weights_only=True``);
    ``save`` writes it with the class's import path as ``_target_``, and
    ``DynamicsModel.load`` dispatches on that path to the class's ``from_state``.
    """

    def __init__(self, *, input_low: Sequence[float] | Tensor,
                 input_high: Sequence[float] | Tensor, d_f: int,
                 invariant_dims: Sequence[int] = ()) -> None:
        self.input_low, self.input_high = as_tensor(input_low), as_tensor(input_high)
        self.d_f = int(d_f)
        if self.input_low.shape != self.input_high.shape or self.input_low.numel() <= d_f:
            raise ValueError("model input bounds must have d_f + d_u entries, got "
                             f"{self.input_low.numel()} for d_f={d_f}")
        if not bool((self.input_low < self.input_high).all()):
            raise ValueError(f"model input bounds need low < high, got {self.input_low.tolist()}"
                             f" and {self.input_high.tolist()}")
        bad = [i for i in invariant_dims if not 0 <= i < d_f]
        if bad:
            raise ValueError(f"invariant_dims {bad} are not GP-state indices 0..{d_f - 1}")
        self.invariant_dims = tuple(int(i) for i in invariant_dims)

    #: GP-state dimensions left out of the model's input (a subset of invariant_dims).
    ignored_inputs: tuple[int, ...] = ()

    def input_names(self, feature_names: Sequence[str], d_u: int) -> list[str]:
        """The model's inputs by name, in the order of its per-input hyperparameters (the
        length-scales): the GP-state dimensions it keeps (``feature_names`` minus
        ``ignored_inputs``), then the actions (``u``, or ``u0``, ``u1``, ...)."""
        kept = [n for i, n in enumerate(feature_names) if i not in self.ignored_inputs]
        return kept + (["u"] if d_u == 1 else [f"u{k}" for k in range(d_u)])

    @abstractmethod
    def fit(self, f: Tensor, u: Tensor, f_next: Tensor) -> dict[str, Any]:
        """Fit on transitions: GP states `N x d_f`, actions `N x d_u`, next `N x d_f`.

        Returns:
            A JSON-ready report of the fit, recorded under ``fit`` in
            ``metrics.jsonl`` (``{}`` if the model has nothing to report). glx's
            own keys: ``status`` (``failed`` when the fit raised and the model fell
            back to other parameters, named in ``fallback``), ``message``,
            ``iterations``, ``mll`` and ``hyperparameters`` (per output lists).
            A fit should not raise on data it cannot fit well: it falls back and
            says so.
        """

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

    @property
    @abstractmethod
    def n_train(self) -> int:
        """Number of training transitions of the last fit (0 before any fit)."""

    # ------------------------------------------------------- derived queries
    def entropy(self, f: Tensor, u: Tensor) -> Tensor:
        """Differential entropy of the prediction at ``(f, u)`` (eq. 8), `...`."""
        _, var = self.predict(f, u)
        return gaussian_entropy(var)

    def predict_mean(self, f: Tensor, u: Tensor) -> Tensor:
        """The predictive mean alone, `... x d_f` (override where it is cheaper)."""
        return self.predict(f, u)[0]

    def mean_rollout(self, f0: Tensor, actions: Tensor,
                     variance: bool = True) -> tuple[Tensor, Tensor | None]:
        """Shoot through the predictive mean, ``x_{t+1} = mu(x_t, u_t)`` (eqs. 15, 22).

        Args:
            f0: start GP states, `b x d_f`.
            actions: `b x H x d_u`.
            variance: also return the variances (``False``: ``None``, and only
                ``predict_mean`` is called, e.g. for the reach cost).

        Returns:
            ``(states, var)``: visited GP states `b x (H+1) x d_f` (``f0`` first) and
            the predictive variance at each ``(x_t, u_t)``, `b x H x d_f`.
        """
        f, states, variances = f0, [f0], []
        for t in range(actions.shape[1]):
            if variance:
                f, var = self.predict(f, actions[:, t])
                variances.append(var)
            else:
                f = self.predict_mean(f, actions[:, t])
            states.append(f)
        return torch.stack(states, dim=1), torch.stack(variances, dim=1) if variance else None

    # ------------------------------------------------- joint (co)variances
    def covariance_points(self, f: Tensor, u: Tensor) -> Any:
        """What ``covariance`` needs of the inputs ``(f, u)`` (`... x P x d_f`, `... x P x
        d_u`), computed once so a fixed set (a reference set) is not redone per call.

        Optional: the joint objectives (``method.objective=logdet``, ``method=mi``)
        need it; a model without joint posterior covariances raises here.
        """
        raise NotImplementedError(f"{type(self).__name__} gives no joint posterior "
                                  "covariances (needed by the logdet and mi objectives)")

    def covariance(self, a: Any, b: Any) -> Tensor:
        """The posterior covariance of the latent next state between two point sets
        (``covariance_points``), per output: `... x d_f x A x B` (no noise)."""
        raise NotImplementedError(f"{type(self).__name__} gives no joint posterior "
                                  "covariances (needed by the logdet and mi objectives)")

    def noise_variance(self) -> Tensor:
        """The observation noise variance per output, `d_f` (what eq. 6 adds)."""
        raise NotImplementedError(f"{type(self).__name__} does not state its noise")

    def prior_variance(self) -> Tensor:
        """The latent prior variance per output, `d_f`: the predictive variance far from
        every datum (the SE kernel's signal variance, in output units). Optional: the
        variance-share objectives (greedy, rhc) need it."""
        raise NotImplementedError(f"{type(self).__name__} does not state its prior variance")

    def target_spread(self) -> Tensor:
        """The standard deviation of each output over the training targets, `d_f` (in
        output units): how much an output varies in what the model has seen. Optional:
        imspe weighs outputs by it."""
        raise NotImplementedError(f"{type(self).__name__} does not state its targets' spread")

    def mean_rollout_jacobian(self, f0: Tensor, actions: Tensor) -> tuple[Tensor, Tensor]:
        """The mean rollout (eq. 15) and its Jacobian in the actions, for least squares.

        This default differentiates ``mean_rollout`` by reverse mode, one output at a
        time (rows are independent, so one pass serves the whole batch); a model with
        cheaper derivatives overrides it.

        Args:
            f0: start GP states, `b x d_f`; actions: `b x H x d_u`.

        Returns:
            ``(states, jac)``: `b x (H+1) x d_f` and `b x (H+1) x d_f x (H d_u)`, where
            ``jac[:, t, i, s * d_u + k] = d x_t[i] / d u_s[k]``.
        """
        b, horizon, d_u = actions.shape
        with torch.enable_grad():
            a = actions.detach().clone().requires_grad_(True)
            states, _ = self.mean_rollout(f0.detach(), a, variance=False)
            flat = states.sum(0).reshape(-1)
            rows = [torch.autograd.grad(v, a, retain_graph=True, allow_unused=True,
                                        materialize_grads=True)[0].reshape(b, -1)
                    for v in flat]
        jac = torch.stack(rows, dim=1).reshape(b, horizon + 1, -1, horizon * d_u)
        return states.detach(), jac

    def condition(self, f: Tensor, u: Tensor, f_next: Tensor) -> DynamicsModel:
        """This model with more transitions seen, its fitted parameters held: the
        posterior given them, no refit (closed-loop execution re-plans with it).

        Optional: ``execution.replan_every`` needs it; a model without it raises here
        (the run refuses the setting before any work).

        Args:
            f, u, f_next: the new transitions, `k x d_f`, `k x d_u`, `k x d_f`.

        Returns:
            A new model; this one is left as it is.
        """
        raise NotImplementedError(f"{type(self).__name__} cannot be conditioned on new "
                                  "transitions without a refit (needed to re-plan within "
                                  "an iteration: execution.replan_every)")

    def mean_jacobian(self, f: Tensor, u: Tensor) -> tuple[Tensor, Tensor, Tensor]:
        """The predictive mean at a batch of points and its Jacobians, for multiple
        shooting (every step of a trajectory linearised at once).

        This default differentiates ``predict_mean`` by reverse mode, one output at a
        time (points are independent, so one pass serves the whole batch); a model with
        cheaper derivatives overrides it.

        Args:
            f: GP states, `P x d_f`; u: actions, `P x d_u`.

        Returns:
            ``(mean, d mean / d f, d mean / d u)``: `P x d_f`, `P x d_f x d_f` and
            `P x d_f x d_u`.
        """
        with torch.enable_grad():
            fg = f.detach().clone().requires_grad_(True)
            ug = u.detach().clone().requires_grad_(True)
            mean = self.predict_mean(fg, ug)
            rows = [torch.autograd.grad(mean[:, i].sum(), (fg, ug), retain_graph=True,
                                        allow_unused=True, materialize_grads=True)
                    for i in range(mean.shape[-1])]
        return (mean.detach(), torch.stack([r[0] for r in rows], dim=1),
                torch.stack([r[1] for r in rows], dim=1))

    # ----------------------------------------------------------- persistence
    @abstractmethod
    def state(self) -> dict[str, Any]:
        """The fitted model as tensors, lists and strings (see the class docstring)."""

    @classmethod
    @abstractmethod
    def from_state(cls, state: dict[str, Any]) -> DynamicsModel:
        """Rebuild a model from ``state()``, predicting exactly as the saved one did."""

    def saved_state(self) -> dict[str, Any]:
        """``state()`` with this class's import path as ``_target_``."""
        cls = type(self)
        return {"_target_": f"{cls.__module__}.{cls.__qualname__}", **self.state()}

    def save(self, path: str | Path) -> None:
        """Write ``saved_state()`` (atomically), for ``DynamicsModel.load``."""
        atomic_write(path, lambda fh: torch.save(self.saved_state(), fh))

    @staticmethod
    def from_saved(state: dict[str, Any], source: str = "model state") -> DynamicsModel:
        """Rebuild a model from ``saved_state()``, importing the class its ``_target_`` names."""
        target = state.get("_target_") if isinstance(state, dict) else None
        if not isinstance(target, str) or "." not in target:
            raise ValueError(f"{source}: not a glx model file (no _target_ naming its class)")
        module, _, name = target.rpartition(".")
        cls = getattr(importlib.import_module(module), name, None)
        if not (isinstance(cls, type) and issubclass(cls, DynamicsModel)):
            raise ValueError(f"{source}: _target_ {target!r} is not a DynamicsModel class")
        return cls.from_state({k: v for k, v in state.items() if k != "_target_"})

    @staticmethod
    def load(path: str | Path) -> DynamicsModel:
        """Load a model file written by ``save`` (``torch.load(weights_only=True)``).

        The class is imported from the file's ``_target_``; no refit happens.
        """
        return DynamicsModel.from_saved(torch.load(path, weights_only=True), str(path))

