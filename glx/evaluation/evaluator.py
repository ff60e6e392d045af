"""Scores a fitted model on fixed evaluation data (paper §IV.B)."""

from __future__ import annotations

import logging
from dataclasses import dataclass

import torch
from torch import Tensor

from glx.evaluation.metrics import calibration, exploration_ratio, mape, nlpd, rmse
from glx.evaluation.reachable import excitation, reachable_states
from glx.models.base import DynamicsModel
from glx.systems.base import System

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class ReachableSet:
    """The reachable-state set's one-step samples (GP states, actions, true next GP
    states) and long-term windows (start GP states, `S x K x d_u` actions, true final GP
    states); see ``glx.evaluation.reachable``."""

    onestep_f: Tensor
    onestep_u: Tensor
    onestep_true: Tensor
    longterm_f0: Tensor
    longterm_u: Tensor
    longterm_true: Tensor

    @classmethod
    def draw(cls, system: System, rollout_length: int, rollouts: int, n: int, starts: int,
             steps: int, gen: torch.Generator) -> ReachableSet:
        x = reachable_states(system, rollout_length, rollouts, n + starts, gen)
        u = system.sample_actions(len(x) - starts, gen)
        true = system.features(system.step(x[starts:], u))
        ok = torch.isfinite(true).all(-1)
        windows = excitation(system, starts, steps, gen)
        ends = system.rollout(windows, x[:starts])[:, -1]
        fine = torch.isfinite(ends).all(-1)
        return cls(system.features(x[starts:])[ok], u[ok], true[ok],
                   system.features(x[:starts])[fine], windows[fine], system.features(ends)[fine])


class Evaluator:
    """One-step and long-term accuracy, exploration ratio.

    The evaluation data are drawn once, from ``seed`` alone (never the run's
    seed), so every method and every seed is scored on the same samples.

    Args:
        system: the true system.
        n_onestep: ``N1``, uniform samples of the evaluation box and actions (eqs. 20-21).
        longterm_steps: ``K``, steps of each long-term mean rollout (eq. 22).
        n_trajectories: ``N2``, fixed test trajectories.
        trajectory_length: steps of each test trajectory (>= ``longterm_steps``).
        starts_per_trajectory: ``N3``, random start states on each trajectory.
        seed: seed of the evaluation data.
        mape_eps: floor of ``|true|`` in MAPE (see ``metrics.mape``).
        reachable_n: states of the reachable-state set (``glx.evaluation.reachable``;
            0: none), scored one-step and long-term beside the paper's box.
        reachable_rollouts: the excitation rollouts it is drawn from.
        reachable_seed: its seed (its own: neither the evaluation's nor a run's).
        rollout_length: the excitation rollouts' length (the run's per-iteration length).
    """

    def __init__(self, system: System, *, n_onestep: int, longterm_steps: int,
                 n_trajectories: int, trajectory_length: int, starts_per_trajectory: int,
                 seed: int = 2022, mape_eps: float = 1e-6, reachable_n: int = 0,
                 reachable_rollouts: int = 192, reachable_seed: int = 2024,
                 rollout_length: int = 41) -> None:
        k = int(longterm_steps)
        for name, v in [("n_onestep", n_onestep), ("longterm_steps", longterm_steps),
                        ("n_trajectories", n_trajectories),
                        ("starts_per_trajectory", starts_per_trajectory)]:
            if int(v) < 1:
                raise ValueError(f"evaluation.{name} must be >= 1, got {v}")
        if trajectory_length < k:
            raise ValueError(f"evaluation.trajectory_length ({trajectory_length}) must be >= "
                             f"evaluation.longterm_steps ({k})")
        self.system, self.longterm_steps, self.mape_eps = system, k, mape_eps
        self.names = system.feature_names
        gen = torch.Generator().manual_seed(seed)
        x = system.sample_states(n_onestep, gen)
        u = system.sample_actions(n_onestep, gen)
        true = system.features(system.step(x, u))
        # a state from which the simulator diverges (NaN next state) cannot be scored
        ok = torch.isfinite(true).all(-1)
        self.onestep_f, self.onestep_u = system.features(x)[ok], u[ok]
        self.onestep_true = true[ok]
        states, actions = system.test_trajectories(n_trajectories, trajectory_length, seed + 1)
        starts = torch.randint(0, trajectory_length - k + 1,
                               (n_trajectories, starts_per_trajectory), generator=gen)
        traj = torch.arange(n_trajectories)[:, None].expand_as(starts).reshape(-1)
        starts = starts.reshape(-1)
        steps = starts[:, None] + torch.arange(k)
        #: each long-term start as ``(trajectory, step)``, `S x 2` (for inspection)
        self.longterm_starts = torch.stack([traj, starts], dim=-1)
        self.longterm_f0 = system.features(states[traj, starts])
        self.longterm_u = actions[traj[:, None], steps]  # S x K x d_u
        self.longterm_true = system.features(states[traj, starts + k])
        # likewise every window of a test trajectory that reaches a diverged state
        window = torch.stack([states[traj, starts + j] for j in range(k + 1)], 1)
        ok_long = torch.isfinite(window).all(-1).all(-1)
        self.longterm_f0, self.longterm_u = self.longterm_f0[ok_long], self.longterm_u[ok_long]
        self.longterm_true = self.longterm_true[ok_long]
        self.longterm_starts = self.longterm_starts[ok_long]
        self.dropped = {"onestep": int((~ok).sum()), "longterm": int((~ok_long).sum())}
        if any(self.dropped.values()):
            log.warning("evaluation: %d of %d one-step samples and %d of %d long-term starts "
                        "left out: the true system diverges there (NaN state)",
                        self.dropped["onestep"], len(ok), self.dropped["longterm"],
                        len(ok_long))
        if not len(self.onestep_true) or not len(self.longterm_true):
            raise ValueError("evaluation: the true system diverges from every evaluation "
                             "state; narrow the box")
        self.grid_idx = [system.box_names.index(d) for d in system.grid_dims]
        self.reachable = None if not reachable_n else ReachableSet.draw(
            system, rollout_length, int(reachable_rollouts), int(reachable_n),
            int(n_trajectories) * int(starts_per_trajectory), k,
            torch.Generator().manual_seed(int(reachable_seed)))

    def _named(self, values: Tensor) -> dict[str, float]:
        return {n: float(v) for n, v in zip(self.names, values, strict=True)}

    @torch.no_grad()
    def onestep(self, model: DynamicsModel) -> tuple[dict, dict]:
        """One-step RMSE (eq. 20) and MAPE (eq. 21) per GP-state dimension."""
        return self._onestep_errors(model.predict(self.onestep_f, self.onestep_u)[0])

    def _onestep_errors(self, mean: Tensor) -> tuple[dict, dict]:
        return (self._named(rmse(mean, self.onestep_true)),
                self._named(mape(mean, self.onestep_true, self.mape_eps)))

    #: the calibration bins' lower edges: distance to the nearest training input in the
    #: GP input scaled to [-1, 1] per coordinate (state box and action bounds)
    CALIBRATION_EDGES = (0.0, 0.1, 0.2, 0.4, 0.8, 1.6)

    @torch.no_grad()
    def onestep_calibration(self, mean: Tensor, var: Tensor, train_f: Tensor,
                            train_u: Tensor) -> dict[str, dict]:
        """From the one-step prediction ``mean, var`` at the evaluation's samples: the
        one-step NLPD per dimension (``metrics.nlpd``) and the standardised errors binned
        by distance from the training inputs (``metrics.calibration``)."""
        z = (self.onestep_true - mean) / var.clamp_min(1e-300).sqrt()
        lo, hi = self.system.feature_bounds()
        lo = torch.cat([lo, self.system.u_min])
        half = (torch.cat([hi, self.system.u_max]) - lo) / 2

        def scaled(f: Tensor, u: Tensor) -> Tensor:
            return (torch.cat([f, u], -1) - lo) / half

        train = scaled(train_f, train_u)
        points = scaled(self.onestep_f, self.onestep_u)
        dist = torch.cat([torch.cdist(c, train).amin(-1) for c in points.split(1024)])
        return {"onestep_nlpd": self._named(nlpd(mean, var, self.onestep_true)),
                "calibration": calibration(z, dist, self.CALIBRATION_EDGES)}

    @torch.no_grad()
    def longterm(self, model: DynamicsModel) -> tuple[dict, dict]:
        """K-step mean rollouts (eq. 22); their RMSE (eq. 23) and MAPE (eq. 24)."""
        f = self._final_state(model, self.longterm_f0, self.longterm_u)
        return (self._named(rmse(f, self.longterm_true)),
                self._named(mape(f, self.longterm_true, self.mape_eps)))

    def _final_state(self, model: DynamicsModel, f0: Tensor, actions: Tensor) -> Tensor:
        """The last state of each ``longterm_steps``-step mean rollout (eq. 22; only it is
        scored), `S x d_f`."""
        f = f0
        for k in range(self.longterm_steps):
            f, _ = model.predict(f, actions[:, k])
        return f

    def exploration(self, states: Tensor) -> float:
        """Exploration ratio (eq. 25) of visited states `N x d_x`."""
        s = self.system
        q = s.to_box(states)[:, self.grid_idx]
        return exploration_ratio(q, s.box_low[self.grid_idx], s.box_high[self.grid_idx],
                                 s.grid_bins)

    def score(self, rmse_by_dim: dict[str, float], which: str) -> float:
        """One number for a model: the mean over dimensions of RMSE divided by the
        spread (standard deviation) of the true values it predicts, ``which`` being
        ``onestep`` or ``longterm`` (0: perfect; about 1: no better than a constant)."""
        spread = self._spread[which]
        return float(sum(rmse_by_dim[n] / float(s) for n, s in zip(self.names, spread,
                                                                  strict=True)) / len(spread))

    @property
    def _spread(self) -> dict[str, Tensor]:
        out = {"onestep": self.onestep_true.std(0).clamp_min(1e-12),
               "longterm": self.longterm_true.std(0).clamp_min(1e-12)}
        if self.reachable is not None:
            out.update(reachable_onestep=self.reachable.onestep_true.std(0).clamp_min(1e-12),
                       reachable_longterm=self.reachable.longterm_true.std(0).clamp_min(1e-12))
        return out

    @torch.no_grad()
    def on_reachable(self, model: DynamicsModel) -> dict:
        """The reachable-state set's one-step RMSE and NLPD, long-term RMSE and both scores."""
        r = self.reachable
        mean, var = model.predict(r.onestep_f, r.onestep_u)
        f = self._final_state(model, r.longterm_f0, r.longterm_u)
        one, long = self._named(rmse(mean, r.onestep_true)), self._named(rmse(f, r.longterm_true))
        return {"reachable_onestep_rmse": one,
                "reachable_onestep_nlpd": self._named(nlpd(mean, var, r.onestep_true)),
                "reachable_longterm_rmse": long,
                "reachable_onestep_score": self.score(one, "reachable_onestep"),
                "reachable_longterm_score": self.score(long, "reachable_longterm")}

    def __call__(self, model: DynamicsModel, visited: Tensor,
                 train: tuple[Tensor, Tensor] | None = None) -> dict:
        """All accuracy metrics, their two scores and the exploration ratio (JSON-ready);
        given the training inputs ``train`` (GP states, actions), also the one-step NLPD
        and the calibration (``onestep_calibration``)."""
        with torch.no_grad():
            mean, var = model.predict(self.onestep_f, self.onestep_u)
        one_rmse, one_mape = self._onestep_errors(mean)
        long_rmse, long_mape = self.longterm(model)
        out = {"onestep_rmse": one_rmse, "onestep_mape": one_mape,
               "longterm_rmse": long_rmse, "longterm_mape": long_mape,
               "exploration_ratio": self.exploration(visited),
               "onestep_score": self.score(one_rmse, "onestep"),
               "longterm_score": self.score(long_rmse, "longterm")}
        if train is not None:
            out.update(self.onestep_calibration(mean, var, *train))
        if self.reachable is not None:
            out.update(self.on_reachable(model))
        return out
