"""Per-iteration diagnostics of an explored trajectory: eq. 26 and where the target was."""

from __future__ import annotations

from typing import Any

import torch
from torch import Tensor

from glx.models.base import DynamicsModel, gaussian_entropy
from glx.systems.base import System


@torch.no_grad()
def entropy_sum(model: DynamicsModel, f: Tensor, actions: Tensor) -> float:
    """Sum of differential entropies along a trajectory (eq. 26, with eq. 8).

    Args:
        model: the model that planned the trajectory.
        f: the trajectory's GP states, `(H+1) x d_f` (the last one is not scored).
        actions: `H x d_u`.
    """
    return float(model.entropy(f[:-1], actions).sum())


@torch.no_grad()
def planned_entropy_sum(model: DynamicsModel, f0: Tensor, actions: Tensor) -> float:
    """Eq. 26 along the model's own mean rollout of ``actions`` from ``f0`` (eq. 15).

    What the planner expected to collect, to set beside ``entropy_sum`` of the
    trajectory the true system took.

    Args:
        f0: start GP state, `d_f`; actions: `H x d_u`.
    """
    _, var = model.mean_rollout(f0[None], actions[None])
    return float(gaussian_entropy(var).sum(-1)[0])


def target_info(system: System, model: DynamicsModel, target: Tensor,
                states: Tensor) -> dict[str, Any]:
    """Where a method's target (x*, x̄0) lies and how close the executed trajectory came.

    The distance is Euclidean in GP-state coordinates divided by
    ``system.normalising_scale`` (half the range over the evaluation box);
    dimensions the model ignores do not count.

    Args:
        target: system-coordinate state, `d_x`; states: the executed trajectory,
            `(H+1) x d_x`.
    """
    q = system.to_box(target)
    width = system.box_high - system.box_low
    on_boundary = ((q - system.box_low).abs() < 1e-6 * width) | (
        (system.box_high - q).abs() < 1e-6 * width)
    scale = system.normalising_scale(model.ignored_inputs)
    dist = ((system.features(states) - system.features(target)) / scale).norm(dim=-1)
    return {"target": {n: float(v) for n, v in zip(system.box_names, q, strict=True)},
            "target_on_boundary": bool(on_boundary.any()),
            "target_boundary_dims": [n for n, b in zip(system.box_names, on_boundary,
                                                       strict=True) if b],
            "target_closest_distance": float(dist.min()),
            "target_closest_step": int(dist.argmin())}


def fit_record(report: dict[str, Any] | None, system: System) -> dict[str, Any]:
    """A model's fit report for ``metrics.jsonl``, per-output lists named by GP state.

    ``hyperparameters`` entries that hold one value per output (``outputscale``,
    ``noise``) become ``{name: value}`` (so TensorBoard shows them); those with a
    list per output (``lengthscale``, over the model's inputs) ``{name: [...]}``.
    ``converged`` is 1.0 for a fit that ended on its own tolerance.
    """
    if not report:
        return {}
    out = {k: v for k, v in report.items() if k != "hyperparameters"}
    out["converged"] = float(report.get("status") == "converged")
    names = system.feature_names
    for key, values in (report.get("hyperparameters") or {}).items():
        if isinstance(values, list) and len(values) == len(names):
            out[key] = dict(zip(names, values, strict=True))
        else:
            out[key] = values
    return out
