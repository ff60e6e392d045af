"""A GP model's scalings and targets, as small objects any model holds.

After botorch's ``InputTransform`` / ``OutcomeTransform`` (``Normalize``,
``Standardize``), with the choices glx documents in docs/decisions.md:

* ``BoundsInputTransform``: the GP input ``(GP state, action)`` to ``[-1, 1]`` with
  fixed bounds (never bounds learned from the growing data), keeping only the inputs
  the model uses;
* ``RmsOutcomeTransform``: each target divided by its root-mean-square over the
  training targets, with no centring, so the prior mean stays zero as in the paper;
* ``Targets``: what the GP learns per output, the next GP state or its change.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import torch
from torch import Tensor

from glx.types import DTYPE

#: the options of ``Targets``: predict ``x_{t+1}`` (the paper) or ``x_{t+1} - x_t``
TARGETS = ("next", "delta")


class BoundsInputTransform:
    """Fixed bounds to ``[-1, 1]``, on the inputs the model keeps.

    A predictor that takes raw inputs folds this map into its factors: an SE
    kernel does not feel the shift, so it needs only ``scale`` per input and an
    infinite length-scale on each dropped one (``full_lengthscale``).

    Args:
        low, high: the bounds of the raw input, `D` each (``low < high``).
        ignored: indices of raw inputs the model leaves out.
    """

    def __init__(self, low: Tensor, high: Tensor, ignored: Sequence[int] = ()) -> None:
        self.low, self.high = low, high
        self.ignored = tuple(int(i) for i in ignored)
        #: indices of the raw inputs the model keeps, `D'`
        self.kept = torch.tensor([i for i in range(low.numel()) if i not in self.ignored])

    def __call__(self, z: Tensor) -> Tensor:
        """Raw inputs `... x D` to the GP's inputs `... x D'`, in ``[-1, 1]`` inside the bounds."""
        z = z[..., self.kept]
        lo, hi = self.low[self.kept], self.high[self.kept]
        return 2 * (z - lo) / (hi - lo) - 1

    @property
    def scale(self) -> Tensor:
        """The map's slope per raw input, ``2 / (high - low)``, `D`."""
        return 2 / (self.high - self.low)

    def full_lengthscale(self, lengthscale: Tensor) -> Tensor:
        """Length-scales over the kept inputs `m x D'` as `m x D`, ``inf`` on the dropped ones."""
        full = torch.full((lengthscale.shape[0], self.low.numel()), float("inf"), dtype=DTYPE)
        full[:, self.kept] = lengthscale
        return full


@dataclass(frozen=True)
class RmsOutcomeTransform:
    """Targets divided by their root-mean-square over the training set, per output.

    No centring: a zero-mean GP on the scaled targets is still zero mean in the
    original units. Fitted anew on each training set (``fit``).

    Attributes:
        scale: the divisor per output, `m`.
    """

    scale: Tensor

    #: the smallest divisor, for an output that is zero on all training targets
    MIN_SCALE = 1e-8

    @classmethod
    def fit(cls, y: Tensor) -> RmsOutcomeTransform:
        """The transform of the training targets ``y``, `N x m`."""
        return cls(y.pow(2).mean(0).sqrt().clamp_min(cls.MIN_SCALE))

    def __call__(self, y: Tensor) -> Tensor:
        """Targets `... x m` in the GP's units."""
        return y / self.scale


class Targets:
    """What the GP learns per GP-state output: ``x_{t+1}`` or ``x_{t+1} - x_t``.

    Args:
        target: ``"next"`` (the paper: every output is the next state) or
            ``"delta"`` (every output is a difference).
        d_f: the GP-state size.
        delta_dims: outputs learned as differences whatever ``target`` says: the
            invariant dimensions a model leaves out of its input, since ``y_{t+1}``
            itself depends on ``y_t``.
    """

    def __init__(self, target: str, d_f: int, delta_dims: Sequence[int] = ()) -> None:
        if target not in TARGETS:
            raise ValueError(f"model.target must be one of {TARGETS}, got {target!r}")
        self.target = target
        #: `d_f`, True where the output is learned as a difference
        self.mask = torch.zeros(d_f, dtype=torch.bool)
        self.mask[list(delta_dims)] = True
        if target == "delta":
            self.mask[:] = True
        #: the mask as `d_f` weights on ``x_t``, or ``None`` where every output is ``x_{t+1}``
        self.weights: Tensor | None = self.mask.to(DTYPE) if bool(self.mask.any()) else None

    def to_targets(self, f: Tensor, f_next: Tensor) -> Tensor:
        """Training targets from transitions: GP states and next states, `N x d_f` each."""
        return torch.where(self.mask, f_next - f, f_next)

    def to_next(self, f: Tensor, prediction: Tensor) -> Tensor:
        """A prediction of the targets at GP states ``f`` as next GP states, `... x d_f`."""
        return prediction if self.weights is None else prediction + f * self.weights
