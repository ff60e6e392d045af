"""Metrics against hand-computed answers; the evaluator against a perfect model."""

from __future__ import annotations

import math

import numpy as np
import pytest
import torch
from scipy.stats import multivariate_normal
from tolerances import reordered_sum, ulps

from glx.evaluation import Evaluator, exploration_ratio, mape, rmse
from glx.models.base import DynamicsModel, gaussian_entropy
from glx.systems import CartPole

D = torch.float64


def test_rmse_and_mape_hand_example():
    pred = torch.tensor([[1.0, 2.0], [3.0, 0.0]], dtype=D)
    true = torch.tensor([[2.0, 2.0], [1.0, 4.0]], dtype=D)
    torch.testing.assert_close(rmse(pred, true), torch.tensor([math.sqrt(2.5), math.sqrt(8)],
                                                              dtype=D))
    # |1-2|/2 = .5, |3-1|/1 = 2 -> 1.25 ; 0/2 = 0, 4/4 = 1 -> .5
    torch.testing.assert_close(mape(pred, true), torch.tensor([1.25, 0.5], dtype=D))


def test_mape_guard_only_prevents_division_by_zero():
    out = mape(torch.tensor([[1.0]], dtype=D), torch.tensor([[0.0]], dtype=D), eps=1e-6)
    assert float(out) == 1e6


def test_entropy_matches_scipy():
    var = torch.tensor([[0.3, 1.7, 4e-4], [2.0, 2.0, 2.0]], dtype=D)
    for row in var:
        ref = multivariate_normal(mean=np.zeros(3), cov=np.diag(row.numpy())).entropy()
        # two formulas of d/2 ln(2 pi e) + 1/2 sum ln var (values ~5): a few roundings
        assert abs(float(gaussian_entropy(row)) - ref) < ulps(abs(ref) + 5, 8)
    # one dimension: eq. 10's 1/2 (1 + ln(2 pi s^2))
    s2 = 0.37
    assert abs(float(gaussian_entropy(torch.tensor([s2], dtype=D)))
               - 0.5 * (1 + math.log(2 * math.pi * s2))) < ulps(2, 8)


def test_exploration_ratio_hand_example():
    low, high = torch.tensor([0.0, 0.0], dtype=D), torch.tensor([1.0, 2.0], dtype=D)
    q = torch.tensor([[0.1, 0.1], [0.15, 0.2], [0.9, 1.9], [1.0, 2.0],  # last two: one cell
                      [0.6, 0.1], [5.0, 0.0]], dtype=D)  # [5, 0] is outside the box
    # 2 x 4 cells; visited: (0,0), (1,3), (1,0)
    assert exploration_ratio(q, low, high, [2, 4]) == 3 / 8


class _TrueModel(DynamicsModel):
    """The cart-pole's own dynamics in GP-state coordinates, with zero variance."""

    def __init__(self, system: CartPole):
        self.system = system

    def fit(self, f, u, f_next):
        pass

    def predict(self, f, u):
        x = torch.stack([f[..., 0], f[..., 1], torch.atan2(f[..., 2], f[..., 3]), f[..., 4]], -1)
        nxt = self.system.features(self.system.step(x, u))
        return nxt, torch.ones_like(nxt)

    def state(self):
        return {}

    @classmethod
    def from_state(cls, state):
        raise NotImplementedError

    @property
    def n_train(self):
        return 0


def test_evaluator_scores_the_true_dynamics_as_perfect():
    sys = CartPole()
    ev = Evaluator(sys, n_onestep=100, longterm_steps=5, n_trajectories=3, trajectory_length=20,
                   starts_per_trajectory=4)
    result = ev(_TrueModel(sys), sys.rollout(sys.sample_actions(30, torch.Generator())))
    for family in ("onestep_rmse", "longterm_rmse"):
        assert set(result[family]) == set(sys.feature_names)
        # the model is the true step itself: the RMSE is 0 up to the evaluator's own
        # rounding of one-step and 5-step values (|x| < 40), far below any model's error
        assert max(result[family].values()) < 1e-9
    assert 0 < result["exploration_ratio"] <= 1


def test_evaluator_data_do_not_depend_on_the_global_seed():
    sys = CartPole()
    kw = dict(n_onestep=10, longterm_steps=2, n_trajectories=2, trajectory_length=5,
              starts_per_trajectory=2)
    torch.manual_seed(0)
    a = Evaluator(sys, **kw)
    torch.manual_seed(1)
    b = Evaluator(sys, **kw)
    assert torch.equal(a.onestep_f, b.onestep_f) and torch.equal(a.longterm_u, b.longterm_u)
    # the first test trajectory starts at x0
    states, _ = sys.test_trajectories(2, 5, seed=7)
    assert torch.equal(states[0, 0], sys.x0)


def test_exploration_ratio_is_exact_for_28_grid_coordinates():
    """10^28 cells overflow an int64 flat index; the ratio must still be exact."""
    g = 28
    low, high = torch.zeros(g, dtype=D), torch.ones(g, dtype=D)
    gen = torch.Generator().manual_seed(0)
    q = torch.rand(50, g, generator=gen, dtype=D)
    q = torch.cat([q, q[:7]])  # 7 repeats: 50 distinct cells
    ratio = exploration_ratio(q, low, high, [10] * g)
    assert ratio == 50 / 10**28 and ratio > 0
    assert exploration_ratio(q[:, :19], low[:19], high[:19], [10] * 19) == 50 / 10**19


def test_states_the_true_system_diverges_from_are_left_out(caplog):
    class Fragile(CartPole):
        def step(self, x, u):  # diverges (NaN) right of y = 10
            out = super().step(x, u)
            out[x[..., 0] > 10] = float("nan")
            return out

    kw = dict(n_onestep=400, longterm_steps=3, n_trajectories=3, trajectory_length=10,
              starts_per_trajectory=4)
    with caplog.at_level("WARNING", logger="glx"):
        ev = Evaluator(Fragile(), **kw)
    full = Evaluator(CartPole(), **kw)
    kept = full.onestep_f[:, 0] <= 10
    assert ev.dropped["onestep"] == int((~kept).sum()) > 50
    torch.testing.assert_close(ev.onestep_true, full.onestep_true[kept])
    assert torch.isfinite(ev.onestep_true).all() and torch.isfinite(ev.longterm_true).all()
    assert "left out" in caplog.text


def test_nlpd_is_scipys_gaussian_log_density():
    from scipy.stats import norm

    from glx.evaluation.metrics import nlpd
    gen = torch.Generator().manual_seed(0)
    mean, true = torch.randn(50, 3, generator=gen, dtype=D), torch.randn(50, 3, generator=gen,
                                                                        dtype=D)
    var = torch.rand(50, 3, generator=gen, dtype=D) + 0.1
    ref = -norm.logpdf(true.numpy(), mean.numpy(), var.sqrt().numpy()).mean(0)
    # the same formula in numpy and torch: a few roundings of values up to ~10
    np.testing.assert_allclose(nlpd(mean, var, true).numpy(), ref, rtol=0, atol=ulps(10, 16))


def test_calibration_bins_by_distance_by_hand():
    from glx.evaluation.metrics import calibration
    z = torch.tensor([[1.0, -1.0], [3.0, 0.0], [0.0, 4.0], [2.0, 2.0]], dtype=D)
    dist = torch.tensor([0.05, 0.15, 0.9, 2.0], dtype=D)
    out = calibration(z, dist, (0.0, 0.1, 1.0))
    assert out["n"] == [1, 2, 1]
    assert out["rms_z"] == pytest.approx([1.0, math.sqrt((9 + 0 + 0 + 16) / 4), 2.0])
    assert calibration(z, dist, (0.0, 5.0))["rms_z"][1] is None  # an empty bin


def test_pooled_calibration_is_the_calibration_of_all_the_points():
    from glx.evaluation.metrics import calibration
    from glx.study.stats import pool_calibration
    gen = torch.Generator().manual_seed(3)
    edges = (0.0, 0.5, 1.0, 2.0)
    parts = [(torch.randn(n, 2, generator=gen, dtype=D) * scale,
              torch.rand(n, generator=gen, dtype=D) * top)
             for n, scale, top in ((40, 1.0, 1.5), (25, 3.0, 3.0), (10, 0.5, 0.4))]
    whole = calibration(torch.cat([z for z, _ in parts]), torch.cat([d for _, d in parts]),
                        edges)
    pooled = pool_calibration([calibration(z, d, edges) for z, d in parts])
    assert pooled["n"] == whole["n"] and pooled["edges"] == whole["edges"]
    # the same squares (all positive: a relative bound) summed in another grouping, then
    # a division and a sqrt
    for a, b in zip(pooled["rms_z"], whole["rms_z"], strict=True):
        assert a == pytest.approx(b, rel=reordered_sum(150, 1.0) + ulps(1, 4))
    with pytest.raises(ValueError, match="bins differ"):
        pool_calibration([calibration(*parts[0], edges), calibration(*parts[1], (0.0, 1.0))])


def test_records_hold_the_nlpd_and_the_calibration(small_cfg, tmp_path):
    from glx.run import run
    (record,) = run(small_cfg("method=random", "n_iter=1"), output_dir=tmp_path)
    assert set(record.onestep_nlpd) == set(record.onestep_rmse)
    assert sum(record.calibration["n"]) == 64  # every one-step sample in some bin


def test_the_reachable_set_lies_on_excitation_rollouts_from_x0():
    """Every drawn state is a state of one of the excitation rollouts from x0 (drawn again
    from the same seed), the actions of each kind within the bounds."""
    from glx.evaluation.reachable import excitation, reachable_states
    sys = CartPole()
    actions = excitation(sys, 6, 41, torch.Generator().manual_seed(3))
    assert actions.shape == (6, 41, 1)
    assert bool(((actions >= sys.u_min) & (actions <= sys.u_max)).all())
    assert bool((actions[2].abs() == float(sys.u_max)).all())  # the bang-bang kind
    x = reachable_states(sys, 41, 6, 50, torch.Generator().manual_seed(3))
    pool = sys.rollout(excitation(sys, 6, 41, torch.Generator().manual_seed(3)))[:, 1:]
    pool = pool.reshape(-1, 4)
    assert x.shape == (50, 4)
    assert all(bool((pool == row).all(-1).any()) for row in x)


def test_the_true_dynamics_score_zero_on_the_reachable_set():
    sys = CartPole()
    ev = Evaluator(sys, n_onestep=20, longterm_steps=4, n_trajectories=2, trajectory_length=10,
                   starts_per_trajectory=5, reachable_n=40, reachable_rollouts=9,
                   rollout_length=20)
    out = ev(_TrueModel(sys), sys.rollout(sys.sample_actions(30, torch.Generator())))
    assert set(out["reachable_onestep_rmse"]) == set(sys.feature_names)
    assert max(out["reachable_onestep_rmse"].values()) < 1e-9
    assert max(out["reachable_longterm_rmse"].values()) < 1e-9
    assert ev.reachable.longterm_u.shape == (10, 4, 1) and len(ev.reachable.onestep_f) == 40


def test_the_prior_means_are_scored_as_zero_and_persistence_by_hand():
    """``glx.evaluation.prior``: x' = 0 errs by the RMS of the true next states, x' = x by
    the RMS of the change; over K long-term steps the prior mean stays where it began."""
    from glx.evaluation.prior import prior_rmse

    sys = CartPole()
    ev = Evaluator(sys, n_onestep=30, longterm_steps=4, n_trajectories=2, trajectory_length=10,
                   starts_per_trajectory=5, reachable_n=40, reachable_rollouts=9,
                   rollout_length=20)
    r = ev.reachable
    sets = {"onestep_rmse": (ev.onestep_f, ev.onestep_true),
            "longterm_rmse": (ev.longterm_f0, ev.longterm_true),
            "reachable_onestep_rmse": (r.onestep_f, r.onestep_true),
            "reachable_longterm_rmse": (r.longterm_f0, r.longterm_true)}
    got = prior_rmse(ev)
    for prior, start in (("x′ = 0", lambda f: np.zeros_like(f)), ("x′ = x", lambda f: f)):
        assert set(got[prior]) == set(sets)
        for family, (f, true) in sets.items():
            f, true = f.numpy(), true.numpy()
            by_hand = np.sqrt(((true - start(f)) ** 2).mean(0))
            # the same n <= 40 non-negative squares summed in another order differ by at
            # most n eps of their sum; the square root halves that, 4 covers the rest
            rtol = 4 * len(f) * np.finfo(float).eps
            np.testing.assert_allclose([got[prior][family][n] for n in sys.feature_names],
                                       by_hand, rtol=rtol, atol=0)
    # without the visited states (runs older than that measure) only the box is scored
    box = Evaluator(sys, n_onestep=30, longterm_steps=4, n_trajectories=2,
                    trajectory_length=10, starts_per_trajectory=5)
    assert all(set(v) == {"onestep_rmse", "longterm_rmse"} for v in prior_rmse(box).values())
