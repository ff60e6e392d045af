"""The ``System`` base: the true dynamics that glx explores (paper §IV.A)."""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from collections.abc import Sequence
from typing import Any

import torch
from torch import Tensor

from glx.systems.checks import finite_number, finite_vector, positive_int
from glx.types import DTYPE


def _vector(key: str, values: Any) -> Tensor:
    """A setting as a ``DTYPE`` vector of finite numbers (see ``checks.finite_vector``)."""
    return torch.as_tensor(finite_vector(key, values))


def pretty_name(name: str) -> str:
    """A coordinate's name for a figure: ``cos_q`` -> ``cos q``, ``q_dot`` -> ``q velocity``."""
    for prefix in ("cos_", "sin_"):
        if name.startswith(prefix):
            return f"{prefix[:-1]} {name[len(prefix):]}"
    return f"{name[:-4]} velocity" if name.endswith("_dot") else name


def wrap_angle(theta: Tensor) -> Tensor:
    """Wrap angles to ``[-pi, pi)``."""
    return torch.remainder(theta + math.pi, 2 * math.pi) - math.pi


class System(ABC):
    """True dynamics of a controlled system, from any state, one state or a batch.

    Three coordinate sets describe a state:

    * the **state** ``x`` (``d_x``, ``state_names``): the system's own coordinates,
      what ``step`` maps, what runs record (cart-pole: ``[y, ydot, theta, thetadot]``);
    * the **GP state** ``features(x)`` (``d_f``, ``feature_names``): what the GP takes
      as input and predicts (cart-pole: ``[y, ydot, sin, cos, thetadot]``). Planning
      rolls the GP forward in these coordinates;
    * the **box coordinates** ``to_box(x)`` (``box_names``): the coordinates of the
      paper's evaluation box (§IV.B), in which one-step evaluation states are sampled,
      the exploration grid (eq. 25) is laid and free states of the planner (x*, x̄0)
      are bounded. ``from_box`` maps them back, differentiably.

    **One state or a batch.** ``step`` maps a state `d_x` and an action `d_u` to the
    next state `d_x`, or a batch `B x d_x`, `B x d_u` to `B x d_x`; ``rollout`` takes
    one action sequence `H x d_u` or a batch `B x H x d_u`, from ``x0``, one start
    state `d_x` or one per sequence `B x d_x`. Other shapes are refused with a
    ``ValueError`` that names them.

    **What a subclass provides.** It sets the three name tuples (class or instance
    attributes) before calling this constructor, and implements ``_step`` (the
    batched one-step map behind ``step``), ``features``, ``to_box`` and
    ``from_box``; everything else has a generic implementation here. A system whose
    simulator keeps internal state between steps (MuJoCo's joint state) overrides
    ``_rollout`` rather than ``rollout``.

    **What the constructor receives, and refuses.** Every value must be finite; a
    bad value raises one ``ValueError`` naming its setting (``system.x0``,
    ``system.box_high``, ...) and what is allowed, before any work.

    Args:
        u_min, u_max: action bounds, `d_u` each; ``u_min < u_max`` elementwise.
        dt: time step in seconds (> 0).
        x0: initial state, `d_x`.
        box_low, box_high: the evaluation box in box coordinates, ``box_low < box_high``.
        grid_dims: names of the box coordinates the exploration grid spans.
        grid_bins: bins per grid dimension.
        invariant_features: GP-state dimensions the dynamics do not depend on
            (cart-pole: ``y``); a model option drops them from the GP input.
    """

    state_names: tuple[str, ...] = ()
    feature_names: tuple[str, ...] = ()
    #: the unit of each GP-state dimension ("" for none, e.g. sin θ), for reports;
    #: empty where unknown
    feature_units: tuple[str, ...] = ()
    box_names: tuple[str, ...] = ()

    def __init__(
        self,
        *,
        u_min: Sequence[float],
        u_max: Sequence[float],
        dt: float,
        x0: Sequence[float],
        box_low: Sequence[float],
        box_high: Sequence[float],
        grid_dims: Sequence[str],
        grid_bins: Sequence[int],
        invariant_features: Sequence[str] = (),
    ) -> None:
        self.u_min = _vector("the action bound u_min", u_min)
        self.u_max = _vector("the action bound u_max", u_max)
        self.dt = finite_number("system.dt", dt, positive=True)
        self.x0 = _vector("system.x0", x0)
        self.box_low = _vector("system.box_low", box_low)
        self.box_high = _vector("system.box_high", box_high)
        self.grid_dims = tuple(grid_dims)
        self.grid_bins = tuple(positive_int("system.grid_bins", b) for b in grid_bins)
        self.invariant_features = tuple(invariant_features)
        self._validate()

    def _validate(self) -> None:
        """Shapes and orderings of the constructor's (already finite) values."""
        if self.u_min.shape != self.u_max.shape:
            raise ValueError(f"the action bounds u_min {self.u_min.tolist()} and u_max "
                             f"{self.u_max.tolist()} must be vectors of one length")
        if not bool((self.u_min < self.u_max).all()):
            raise ValueError(f"need u_min < u_max elementwise, got u_min="
                             f"{self.u_min.tolist()}, u_max={self.u_max.tolist()}")
        if self.x0.shape != (self.d_x,):
            raise ValueError(f"system.x0 {self.x0.tolist()} must have {self.d_x} entries "
                             f"({', '.join(self.state_names)})")
        n_box = len(self.box_names)
        if self.box_low.shape != (n_box,) or self.box_high.shape != (n_box,):
            raise ValueError(f"system.box_low/box_high need {n_box} entries "
                             f"({', '.join(self.box_names)}), got {self.box_low.tolist()} "
                             f"and {self.box_high.tolist()}")
        if not bool((self.box_low < self.box_high).all()):
            raise ValueError(f"need system.box_low < system.box_high, got "
                             f"{self.box_low.tolist()} and {self.box_high.tolist()}")
        unknown = [d for d in self.grid_dims if d not in self.box_names]
        if unknown or len(self.grid_dims) != len(self.grid_bins):
            raise ValueError(f"system.grid_dims {list(self.grid_dims)} must name box "
                             f"coordinates {list(self.box_names)}, one bin count each "
                             f"(got system.grid_bins {list(self.grid_bins)})")
        unknown = [d for d in self.invariant_features if d not in self.feature_names]
        if unknown:
            raise ValueError(f"system.invariant_features {unknown} are not GP-state "
                             f"dimensions {list(self.feature_names)}")

    # ----------------------------------------------------------------- sizes
    @property
    def d_x(self) -> int:
        return len(self.state_names)

    @property
    def d_u(self) -> int:
        return int(self.u_min.numel())

    @property
    def d_f(self) -> int:
        return len(self.feature_names)

    @property
    def feature_labels(self) -> tuple[str, ...]:
        """The GP-state dimensions' names for figures and tables.

        Default: from ``feature_names``, ``cos_q`` as ``cos q``, ``sin_q`` as ``sin q``
        and ``q_dot`` as ``q velocity`` (MJCF joint names); a system with
        conventional symbols overrides it (cart-pole: ``ẏ``, ``θ̇``).
        """
        return tuple(pretty_name(n) for n in self.feature_names)

    #: two box coordinates (``box_names``) that a trajectory figure draws by default
    projection: tuple[str, str] | None = None

    def default_projection(self) -> tuple[str, str]:
        """``projection``, else the first two box coordinates."""
        names = self.box_names
        return self.projection or (names[0], names[min(1, len(names) - 1)])

    def box_of_features(self, f: Tensor) -> Tensor:
        """Box coordinates of GP states (`... x d_f` -> `... x d_box`): for drawing and
        measuring predicted states, which are GP states. Default: where the GP state is
        the state (MuJoCo systems), ``to_box(f)``; a system whose GP state differs
        overrides it."""
        if self.feature_names != self.state_names:
            raise NotImplementedError(f"{type(self).__name__} must give box_of_features")
        return self.to_box(f)

    # -------------------------------------------------------------- contract
    def step(self, x: Tensor, u: Tensor) -> Tensor:
        """True one-step map from any state, for one state or a batch.

        Args:
            x: a state `d_x`, or states `B x d_x`.
            u: an action `d_u` (with one state), or actions `B x d_u`; clipped to
                the bounds.

        Returns:
            The next state `d_x`, or next states `B x d_x`.
        """
        single = x.ndim == 1
        xb, ub = (x[None], u[None]) if single else (x, u)
        if xb.ndim != 2 or xb.shape[1] != self.d_x or tuple(ub.shape) != (len(xb), self.d_u):
            raise ValueError(f"step takes a state `d_x` and an action `d_u`, or `B x d_x` and "
                             f"`B x d_u` (d_x = {self.d_x}, d_u = {self.d_u}); got x of shape "
                             f"{tuple(x.shape)} and u of shape {tuple(u.shape)}")
        nxt = self._step(xb, ub)
        return nxt[0] if single else nxt

    @abstractmethod
    def _step(self, x: Tensor, u: Tensor) -> Tensor:
        """The batched one-step map behind ``step``.

        Args:
            x: states, `B x d_x`.
            u: actions, `B x d_u`; to be clipped to the bounds.

        Returns:
            Next states, `B x d_x`.
        """

    @abstractmethod
    def features(self, x: Tensor) -> Tensor:
        """GP state of ``x`` (`... x d_x` -> `... x d_f`), differentiable."""

    @abstractmethod
    def to_box(self, x: Tensor) -> Tensor:
        """Box coordinates of states (`... x d_x` -> `... x d_box`)."""

    @abstractmethod
    def from_box(self, q: Tensor) -> Tensor:
        """States from box coordinates (`... x d_box` -> `... x d_x`), differentiable."""

    # ------------------------------------------------------------ generic parts
    def clip(self, u: Tensor) -> Tensor:
        """Actions clipped to ``[u_min, u_max]``."""
        return torch.maximum(torch.minimum(u, self.u_max), self.u_min)

    def feature_bounds(self) -> tuple[Tensor, Tensor]:
        """Fixed lower/upper bounds of the GP state over the evaluation box.

        Used to normalise GP inputs with bounds that do not move as data grow.
        Computed once, from the box corners and a dense sample of the box.
        """
        if getattr(self, "_feature_bounds", None) is None:
            self._feature_bounds = self._compute_feature_bounds()
        return self._feature_bounds

    def normalising_scale(self, ignored: Sequence[int] = ()) -> Tensor:
        """Half the range of each GP-state dimension over the evaluation box, `d_f`.

        The unit in which distances to a target and the reach cost's weights are
        measured. Dimensions in ``ignored`` (those a model leaves out of its input)
        get an infinite scale: they contribute nothing to a distance or a cost.
        """
        lo, hi = self.feature_bounds()
        scale = (hi - lo) / 2
        scale[list(ignored)] = float("inf")
        return scale

    def _compute_feature_bounds(self) -> tuple[Tensor, Tensor]:
        gen = torch.Generator().manual_seed(0)
        q = self.box_low + (self.box_high - self.box_low) * torch.rand(
            4096, len(self.box_names), generator=gen, dtype=DTYPE)
        corners = torch.stack([self.box_low, self.box_high])
        f = self.features(self.from_box(torch.cat([q, corners])))
        return f.min(0).values, f.max(0).values

    def resolved_settings(self) -> dict[str, Any]:
        """Constructor settings the system worked out itself (e.g. estimated limits).

        The run writes them into its ``config.yaml`` under ``system.``, so the
        file states the system that ran; default: none.
        """
        return {}

    def sample_states(self, n: int, generator: torch.Generator) -> Tensor:
        """``n`` states drawn uniformly from the evaluation box, `n x d_x`."""
        q = self.box_low + (self.box_high - self.box_low) * torch.rand(
            n, len(self.box_names), generator=generator, dtype=DTYPE)
        return self.from_box(q)

    def sample_actions(self, n: int, generator: torch.Generator) -> Tensor:
        """``n`` actions uniform in the bounds, `n x d_u`."""
        r = torch.rand(n, self.d_u, generator=generator, dtype=DTYPE)
        return self.u_min + (self.u_max - self.u_min) * r

    def rollout(self, actions: Tensor, x_start: Tensor | None = None) -> Tensor:
        """Apply action sequences to the true system.

        Args:
            actions: `B x H x d_u` (or `H x d_u` for a single sequence).
            x_start: one start state `d_x` for every sequence, or one per sequence
                `B x d_x` (`1 x d_x` with a single sequence); default ``x0``.

        Returns:
            Visited states `B x (H+1) x d_x` (or `(H+1) x d_x`), the start included.
        """
        single = actions.ndim == 2
        batch = actions[None] if single else actions
        x = self.x0 if x_start is None else x_start
        if x.ndim == 1:
            x = x.expand(len(batch), -1)
        if batch.ndim != 3 or batch.shape[2] != self.d_u or tuple(x.shape) != (len(batch),
                                                                               self.d_x):
            shown = None if x_start is None else tuple(x_start.shape)
            raise ValueError(f"rollout takes actions `H x d_u` or `B x H x d_u` and a start "
                             f"`d_x` or `B x d_x` (d_x = {self.d_x}, d_u = {self.d_u}); got "
                             f"actions of shape {tuple(actions.shape)} and x_start of shape "
                             f"{shown}")
        out = self._rollout(batch, x.to(DTYPE))
        return out[0] if single else out

    def _rollout(self, actions: Tensor, x: Tensor) -> Tensor:
        """Batched rollout: actions `B x H x d_u` from states `B x d_x`."""
        states = [x]
        for t in range(actions.shape[1]):
            x = self.step(x, actions[:, t])
            states.append(x)
        return torch.stack(states, dim=1)

    def trajectory_starts(self, n: int, generator: torch.Generator) -> Tensor:
        """Start states of the long-term test trajectories: states the system can be
        in. Default: ``sample_states``, uniform in the evaluation box."""
        return self.sample_states(n, generator)

    def test_trajectories(
        self, n: int, length: int, seed: int
    ) -> tuple[Tensor, Tensor]:
        """Fixed long-term test trajectories (eqs. 22-24), independent of the run seed.

        The first starts at ``x0``, the others at ``trajectory_starts`` (default:
        random states of the evaluation box); actions are piecewise constant, each
        segment 5-15 steps long with a level uniform in the bounds (smooth random
        actions).

        Returns:
            states `n x (length+1) x d_x`, actions `n x length x d_u`.
        """
        gen = torch.Generator().manual_seed(seed)
        starts = torch.cat([self.x0[None], self.trajectory_starts(n - 1, gen)])
        actions = torch.empty(n, length, self.d_u, dtype=DTYPE)
        for i in range(n):
            t = 0
            while t < length:
                seg = int(torch.randint(5, 16, (1,), generator=gen))
                actions[i, t:t + seg] = self.sample_actions(1, gen)
                t += seg
        return self.rollout(actions, starts), actions
