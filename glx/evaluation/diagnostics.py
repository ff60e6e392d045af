"""Per-iteration diagnostics of an explored trajectory: eq. 26 and where the target was."""

from __future__ import annotations

from typing import Any

import torch
from torch import Tensor

from glx.models.base import DynamicsModel, gaussian_entropy
from glx.outputs import REACHED_WITHIN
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
def predicted_path(model: DynamicsModel, f0: Tensor, actions: Tensor) -> tuple[Tensor, float]:
    """The model's own mean rollout of ``actions`` from ``f0`` (eq. 15) and eq. 26 along it.

    What the planner expected: the path (to set beside the one the true system took)
    and the entropy sum it expected to collect (beside ``entropy_sum``).

    Args:
        f0: start GP state, `d_f`; actions: `H x d_u`.

    Returns:
        ``(states (H+1) x d_f, entropy sum)``.
    """
    states, var = model.mean_rollout(f0[None], actions[None])
    return states[0], float(gaussian_entropy(var).sum(-1)[0])


def _distance(system: System, model: DynamicsModel, a: Tensor, b: Tensor) -> Tensor:
    """Distance between GP states in box half-widths (dimensions the model ignores left out)."""
    return ((a - b) / system.normalising_scale(model.ignored_inputs)).norm(dim=-1)


def _box(system: System, f: Tensor) -> dict[str, float]:
    return {n: float(v) for n, v in zip(system.box_names, system.box_of_features(f),
                                        strict=True)}


def segment_info(system: System, model: DynamicsModel, start: int, predicted: Tensor,
                 states: Tensor) -> dict[str, Any]:
    """Where the model said the informative segment would begin, and where it began.

    Args:
        start: the step the segment begins at (after the steering, ``M``).
        predicted: the model's mean rollout of the executed actions, `(H+1) x d_f`.
        states: the executed trajectory (true system), `(H'+1) x d_x`.

    Returns:
        ``segment_start``, ``segment_start_predicted`` and ``segment_start_true`` (box
        coordinates) and ``segment_start_error`` (their distance in box half-widths);
        only ``segment_start`` when the rollout stopped before it.
    """
    out: dict[str, Any] = {"segment_start": int(start)}
    if start < len(states):
        true = system.features(states[start])
        out.update(segment_start_predicted=_box(system, predicted[start]),
                   segment_start_true=_box(system, true),
                   segment_start_error=float(_distance(system, model, predicted[start], true)))
    return out


def target_info(system: System, model: DynamicsModel, target: Tensor,
                states: Tensor) -> dict[str, Any]:
    """Where a method's target (x*, x̄0) lies and how close the executed trajectory came.

    The distance is Euclidean in GP-state coordinates divided by
    ``system.normalising_scale`` (half the range over the evaluation box);
    dimensions the model ignores do not count. ``target_reached``: the trajectory
    came within ``glx.outputs.REACHED_WITHIN`` (0.25) half-widths.

    Args:
        target: system-coordinate state, `d_x`; states: the executed trajectory,
            `(H+1) x d_x`.
    """
    q = system.to_box(target)
    width = system.box_high - system.box_low
    on_boundary = ((q - system.box_low).abs() < 1e-6 * width) | (
        (system.box_high - q).abs() < 1e-6 * width)
    dist = _distance(system, model, system.features(states), system.features(target))
    return {"target": {n: float(v) for n, v in zip(system.box_names, q, strict=True)},
            "target_on_boundary": bool(on_boundary.any()),
            "target_boundary_dims": [n for n, b in zip(system.box_names, on_boundary,
                                                       strict=True) if b],
            "target_closest_distance": float(dist.min()),
            "target_closest_step": int(dist.argmin()),
            "target_reached": bool(dist.min() <= REACHED_WITHIN)}


def plan_diagnostics(system: System, model: DynamicsModel, predicted: Tensor, states: Tensor,
                     segment_start: int | None = None,
                     target: Tensor | None = None) -> dict[str, Any]:
    """Where the plan said the system would go and where it went: the records'
    ``segment_*`` (``segment_info``) and ``target_*`` (``target_info``) keys, for a method
    with an informative segment and a target (neither: ``{}``)."""
    info: dict[str, Any] = {}
    if segment_start is not None:
        info.update(segment_info(system, model, segment_start, predicted, states))
    if target is not None:
        info.update(target_info(system, model, target, states))
    return info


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
