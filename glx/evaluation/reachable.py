"""An evaluation set of states the system really visits, beside the paper's box.

The paper scores one-step predictions on states uniform in an evaluation box. Where most
of a box lies beyond what the system can reach in an iteration (Reacher-v2's fingertip
speeds; most of the cart-pole's 4-D box), every method's error there is the box's
spread, and the measure cannot tell methods apart. This set holds states the system
visits from ``x0`` within one iteration's rollout (``rollout_length`` actions) under
broad random excitation, drawn from a seed of its own, so that no method's data are in
it: ``rollouts`` rollouts of three kinds in turn — independent uniform actions;
piecewise-constant levels held 2-15 steps; bang-bang, each actuator at a bound, flipping
with a probability per step spread from 0.02 to 0.5 over the rollouts — from which the
set's states are drawn at random steps, each with an action uniform in the bounds for
the one-step scores, and as starts of ``K``-step action windows of the same three kinds
for the long-term scores.
"""

from __future__ import annotations

import torch
from torch import Tensor

from glx.systems.base import System
from glx.types import DTYPE


def excitation(system: System, n: int, length: int, gen: torch.Generator) -> Tensor:
    """``n`` action sequences of ``length`` steps of the three kinds, `n x length x d_u`."""
    lo, hi = system.u_min, system.u_max
    actions = torch.empty(n, length, system.d_u, dtype=DTYPE)
    for i in range(n):
        kind = i % 3
        if kind == 0:
            actions[i] = system.sample_actions(length, gen)
        elif kind == 1:
            t = 0
            while t < length:
                seg = int(torch.randint(2, 16, (1,), generator=gen))
                actions[i, t:t + seg] = system.sample_actions(1, gen)
                t += seg
        else:
            p = 0.02 + 0.48 * (i // 3) / max(1, (n - 1) // 3)
            sign = torch.where(torch.rand(system.d_u, generator=gen) < 0.5, -1.0, 1.0)
            for t in range(length):
                flip = torch.rand(system.d_u, generator=gen) < p
                sign = torch.where(flip, -sign, sign)
                actions[i, t] = torch.where(sign > 0, hi, lo)
    return actions


def reachable_states(system: System, rollout_length: int, rollouts: int, n: int,
                     gen: torch.Generator) -> Tensor:
    """``n`` states drawn from ``rollouts`` excitation rollouts of ``rollout_length`` steps
    from ``x0`` (every step after the start, the non-finite ones left out), `n x d_x`."""
    states = system.rollout(excitation(system, rollouts, rollout_length, gen))
    pool = states[:, 1:].reshape(-1, system.d_x)
    pool = pool[torch.isfinite(pool).all(-1)]
    return pool[torch.randperm(len(pool), generator=gen)[:n]]
