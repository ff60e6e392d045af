"""Steering (eqs. 14, 18) by multiple shooting: lifted Gauss-Newton on the GP mean.

Why by hand: no library in the stack solves a batch of small multiple-shooting problems
on a torch model. The states ``x_1..x_M`` are variables beside the actions
``u_0..u_{M-1}``, so an iteration linearises the GP mean at *all* steps at once — one
batched prediction with its Jacobian (``DynamicsModel.mean_jacobian``):
``mu_t, A_t = d mu / d x, B_t = d mu / d u`` — instead of a sequential rollout.

The step (Gauss-Newton with the dynamics linearised; Albersmeyer & Diehl's lifted Newton,
SIAM J. Optim. 2010): with the defects ``d_t = mu(x_t, u_t) - x_{t+1}``, the step
``(du, dx)`` makes the linearised dynamics hold exactly, ``dx_{t+1} = A_t dx_t +
B_t du_t + d_t`` with ``dx_0 = 0``, so ``dx = S du + s`` (condensing:
``[S | s]_{t+1} = A_t [S | s]_t + [B_t in step t's columns | d_t]``, one batched product
a step). The reach cost is affine in ``(x, u)``, so in the actions it is the
single-shooting least-squares problem around the *linearised* trajectory ``x + s`` with
Jacobian ``S``, whose damped, bound-projected step is glx's Levenberg-Marquardt step
(``glx.planning.least_squares``). A trial is judged by the merit
``phi = |r(x, u)|^2 + rho |W d|^2`` (the reach cost at the lifted states plus the
defects weighted as the terminal state, ``W = sqrt(Q_T)``): the cost part of its
linear model is exact, so the predicted decrease is ``phi - |r(x', u')|^2`` and a trial
is accepted where its new defects take less than a share of it; ``rho`` grows where
closing the defects raises the cost. Each start stops on its own test (defects below
``dtol`` and a step gaining less than ``ftol``) and leaves the batch.

The starts are consistent (their states are the single-shooting rollout of their
actions, no defects). The executed actions are the solution's ``u``; the planner scores
them by their own single-shooting mean rollout, and reports the final defect.
"""

from __future__ import annotations

from dataclasses import dataclass

import torch
from torch import Tensor

from glx.planning.base import Steering
from glx.planning.least_squares import _step
from glx.planning.objectives import reach_residuals_of


@dataclass(frozen=True)
class ShootingResult:
    """Per start: the actions `b x n` (``n = M d_u``), the reach cost at the final lifted
    states `b`, the largest defect (weighted by ``sqrt(Q_T)``, in the reach cost's
    normalised units) `b`, the iterations `b` and whether the start stopped on its
    tolerances (rather than ``maxiter``) `b`."""

    x: Tensor
    lifted_cost: Tensor
    defect: Tensor
    iterations: Tensor
    converged: Tensor


@dataclass
class _Lifted:
    """Lifted trajectories (actions `b x n`, states `b x (M+1) x d_f`) and the mean's
    linearisation along them (``A`` `b x M x d_f x d_f`, ``B`` `b x M x d_f x d_u`,
    defects `b x M x d_f`)."""

    u: Tensor
    states: Tensor
    a: Tensor
    b: Tensor
    defects: Tensor

    @classmethod
    def at(cls, problem: Steering, u: Tensor, states: Tensor) -> _Lifted:
        """Linearise the mean at every step of the given trajectories, in one call."""
        batch, horizon, d_f = len(u), problem.horizon, states.shape[-1]
        mean, a, bu = problem.linearise(states[:, :-1].reshape(batch * horizon, d_f),
                                        u.reshape(batch * horizon, -1))
        return cls(u, states, a.reshape(batch, horizon, d_f, d_f).contiguous(),
                   bu.reshape(batch, horizon, d_f, -1).contiguous(),
                   mean.reshape(batch, horizon, d_f) - states[:, 1:])

    def rows(self, idx: Tensor) -> _Lifted:
        return _Lifted(self.u[idx], self.states[idx], self.a[idx], self.b[idx],
                       self.defects[idx])

    def put(self, idx: Tensor, other: _Lifted) -> None:
        """Overwrite rows ``idx`` with ``other``'s."""
        self.u[idx], self.states[idx], self.a[idx] = other.u, other.states, other.a
        self.b[idx], self.defects[idx] = other.b, other.defects

    def cost(self, problem: Steering) -> Tensor:
        """The reach cost at the lifted states, `b`."""
        err = self.states - problem.target
        actions = self.u.reshape(len(self.u), problem.horizon, -1)
        return ((err[:, :-1] ** 2 * problem.q).sum((-1, -2))
                + (actions**2 * problem.r).sum((-1, -2)) + (err[:, -1] ** 2 * problem.q_t).sum(-1))

    def defect_norm(self, problem: Steering) -> Tensor:
        """``|W d|^2`` per start, the defects weighted as the terminal state, `b`."""
        return (self.defects**2 * problem.q_t).sum((-1, -2))

    def condensed(self) -> tuple[Tensor, Tensor]:
        """The linearised trajectory ``x + s`` `b x (M+1) x d_f` and its Jacobian in the
        actions ``S`` `b x (M+1) x d_f x n`."""
        batch, horizon, d_f, d_u = *self.defects.shape, self.b.shape[-1]
        n = horizon * d_u
        # C_t = [B_t in step t's columns | d_t] for every step at once, time first
        c = self.u.new_zeros(horizon, batch, d_f, horizon, d_u)
        steps = torch.arange(horizon)
        c[steps, :, :, steps] = self.b.transpose(0, 1)
        c = torch.cat([c.reshape(horizon, batch, d_f, n),
                       self.defects.transpose(0, 1)[..., None]], dim=-1)
        a = self.a.transpose(0, 1).contiguous()
        sens = self.u.new_zeros(horizon + 1, batch, d_f, n + 1)
        for t in range(horizon):  # [S | s]_{t+1} = A_t [S | s]_t + C_t
            torch.baddbmm(c[t], a[t], sens[t], out=sens[t + 1])
        sens = sens.transpose(0, 1)
        return self.states + sens[..., n], sens[..., :n]


def _trial(problem: Steering, now: _Lifted, lam: Tensor, lower: Tensor, upper: Tensor,
           flat_below: Tensor) -> tuple[_Lifted, Tensor]:
    """The damped, projected Gauss-Newton trial of each start (linearised at its lifted
    trajectory) and whether its projected gradient is below ``flat_below``."""
    lin_states, sens = now.condensed()
    actions = now.u.reshape(len(now.u), problem.horizon, -1)
    r, jac = reach_residuals_of(lin_states, sens, actions, problem.target, problem.q,
                                problem.r, problem.q_t)
    g = torch.einsum("bmn,bm->bn", jac, r)
    projected = now.u - torch.maximum(torch.minimum(now.u - g, upper), lower)
    trial_u, _ = _step(r, jac, now.u, lower, upper, lam)
    trial_states = lin_states + (sens @ (trial_u - now.u)[:, None, :, None])[..., 0]
    return _Lifted.at(problem, trial_u, trial_states), projected.abs().amax(-1) <= flat_below


def solve_shooting(problem: Steering, u0: Tensor, lower: Tensor, upper: Tensor, *,
                   maxiter: int = 50, ftol: float = 1e-10, dtol: float = 1e-8,
                   gtol: float = 1e-10, rho: float = 1.0, lam0: float = 1e-3
                   ) -> ShootingResult:
    """Minimise the reach cost of ``problem`` by lifted Gauss-Newton from each row of ``u0``.

    Args:
        u0: starting actions `b x n`, projected onto the box; the starting states are
            their single-shooting rollout (no defects).
        lower, upper: action bounds, `n` each.
        maxiter: iterations (trial steps) per start.
        ftol: a start stops when an accepted step lowers the merit by less than ``ftol``
            times its value, its defects below ``dtol``.
        dtol: the largest ``|W d|^2`` a converged start may keep.
        gtol: a start stops when its projected gradient's largest entry is below
            ``gtol`` times ``1 + merit``, its defects below ``dtol``.
        rho: the defects' initial weight in the merit.
        lam0: the initial damping.
    """
    u = torch.maximum(torch.minimum(u0.clone(), upper), lower)
    b = len(u)
    cur = _Lifted.at(problem, u, problem.rollout(u.reshape(b, problem.horizon, -1)))
    lam = torch.full((b,), lam0, dtype=u.dtype)
    nu = torch.full((b,), 2.0, dtype=u.dtype)
    rho_t = torch.full((b,), float(rho), dtype=u.dtype)
    iterations = torch.zeros(b, dtype=torch.long)
    converged = torch.zeros(b, dtype=torch.bool)
    running = torch.isfinite(cur.cost(problem))
    for _ in range(maxiter):
        idx = running.nonzero().flatten()
        if not len(idx):
            break
        now = cur.rows(idx)
        cost, defects = now.cost(problem), now.defect_norm(problem)
        merit = cost + rho_t[idx] * defects
        trial, flat = _trial(problem, now, lam[idx], lower, upper, gtol * (1 + merit))
        flat = flat & (defects <= dtol)
        new_cost, new_defects = trial.cost(problem), trial.defect_norm(problem)
        predicted = merit - new_cost
        # where closing the defects raises the cost, weigh them more from now on
        raise_rho = (predicted <= 0) & (defects > 0)
        rho_t[idx[raise_rho]] = torch.maximum(
            2 * rho_t[idx[raise_rho]], 2 * (new_cost - cost)[raise_rho] / defects[raise_rho])
        gain = predicted - rho_t[idx] * new_defects
        accept = (torch.isfinite(new_cost) & torch.isfinite(new_defects) & (predicted > 0)
                  & (gain > 1e-4 * predicted))
        small = accept & (gain <= ftol * merit) & (new_defects <= dtol)
        iterations[idx] += 1
        a = idx[accept]
        cur.put(a, trial.rows(accept))
        ratio = gain[accept] / predicted[accept]
        lam[a], nu[a] = lam[a] * torch.clamp(1 - (2 * ratio - 1) ** 3, min=1 / 3), 2.0
        rejected = idx[~accept & ~raise_rho]
        lam[rejected], nu[rejected] = lam[rejected] * nu[rejected], nu[rejected] * 2
        converged[idx[flat | small]] = True
        running[idx[flat | small | (lam[idx] > 1e16)]] = False
    return ShootingResult(x=cur.u, lifted_cost=cur.cost(problem),
                          defect=(cur.defects.abs() * problem.q_t.sqrt()).amax((-1, -2)),
                          iterations=iterations, converged=converged)
