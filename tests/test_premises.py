"""Tests that would have caught the study's diagnosis (issue 16): the premises the
paper's mechanism rests on, each planning objective recomputed from a run's own
records by an independent formula, and the evaluation data's distribution.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
import torch
from conftest import compose_cfg
from scipy.stats import kstest

from glx.build import build
from glx.evaluation import entropy_sum
from glx.outputs import REACHED_WITHIN
from glx.run import run

# its module-scoped fixtures are built once: its tests share one xdist worker
pytestmark = pytest.mark.xdist_group(__name__)

D = torch.float64


# ------------------------------------------------ premises on a controllable toy
@pytest.fixture(scope="module")
def integrator():
    """The double integrator with an accurate GP (200 random transitions)."""
    cfg = compose_cfg(["system=double_integrator", "method=glob", "planner.restarts=4",
                       "planner.maxiter=100"], shrink=False)
    system, model, _, _ = build(cfg)
    gen = torch.Generator().manual_seed(0)
    x = system.sample_states(200, gen)
    u = system.sample_actions(200, gen)
    model.fit(x, u, system.step(x, u))
    return cfg, system, model


def test_a_steering_method_reaches_a_reachable_target(integrator):
    """Steering (eq. 14) through an accurate GP brings the true system to the target."""
    cfg, system, model = integrator
    _, _, method, _ = build(compose_cfg(["system=double_integrator", "method=sepa"],
                                        shrink=False))
    for target in ([1.0, 0.0], [-0.8, 0.0], [0.5, 0.5]):  # well inside what 30 steps reach
        t = torch.tensor(target, dtype=D)
        actions, _ = method.steer(model, system, t, 30, torch.Generator().manual_seed(1))
        states = system.rollout(system.clip(actions))
        dist = ((states - t) / system.normalising_scale()).norm(dim=-1)
        # within what glx counts as reached, all the way at the end (eq. 14's running
        # cost trades the last step's precision for a faster approach: the optimum of
        # the cost itself stops about 0.1 short of (0.5, 0.5))
        assert float(dist.min()) < REACHED_WITHIN / 2, (target, dist)
        assert float(dist[-1]) < REACHED_WITHIN, (target, dist)


def test_globs_local_phase_gains_more_entropy_than_sepas_extra_steering(integrator):
    """After the same steering horizon, Glob's T local steps (eq. 16) collect more of
    eq. 26 along the true trajectory than Sepa spends on T more steering steps."""
    cfg, system, model = integrator
    m, t = 20, 10
    gen = torch.Generator().manual_seed(2)
    common = ["system=double_integrator", f"rollout_length={m + 1 + t}", "planner.restarts=4",
              "planner.maxiter=100"]
    _, _, glob, _ = build(compose_cfg([*common, "method=glob", f"method.M={m}", f"method.T={t}"],
                                      shrink=False))
    _, _, sepa, _ = build(compose_cfg([*common, "method=sepa", f"method.M={m + t}"],
                                      shrink=False))
    gains = {}
    for name, method in (("glob", glob), ("sepa", sepa)):
        actions = system.clip(method.propose(model, system, gen).actions)
        states = system.rollout(actions)
        window = slice(m + 1, m + 1 + t)  # Glob's local phase; Sepa's last steering steps
        gains[name] = entropy_sum(model, states[window.start:window.stop + 1],
                                  actions[window])
    assert gains["glob"] > gains["sepa"] + 1.0, gains


# ------------------------------------- objectives recomputed from a run's records
def _dense_predict(model, f, u):
    """Eqs. 5-6 written out densely from the fitted model's data and hyperparameters."""
    tf, tu, tn = model.train_data
    lo, hi = model.input_transform.low, model.input_transform.high
    keep = list(model.input_transform.kept)

    def scaled(a, b):
        z = torch.cat([a, b], -1)
        return (2 * (z - lo) / (hi - lo) - 1)[..., keep]

    x, z = scaled(tf, tu), scaled(f, u)
    delta = model.targets.mask
    y = torch.where(delta, tn - tf, tn) / model.y_scale
    means, variances = [], []
    for j in range(y.shape[1]):
        ls, sf2, sn2 = model.lengthscale[j], model.outputscale[j], model.noise[j]

        def k(a, b, ls=ls, sf2=sf2):
            return sf2 * torch.exp(-0.5 * (((a[:, None] - b[None]) / ls) ** 2).sum(-1))

        kxx = k(x, x) + sn2 * torch.eye(len(x), dtype=D)
        kzx = k(z, x)
        means.append(kzx @ torch.linalg.solve(kxx, y[:, j]) * model.y_scale[j])
        latent = sf2 - (kzx @ torch.linalg.solve(kxx, kzx.T)).diagonal()
        variances.append((latent + sn2) * model.y_scale[j] ** 2)
    mean = torch.stack(means, -1) + torch.where(delta, f, torch.zeros_like(f))
    return mean, torch.stack(variances, -1)


def _dense_rollout(model, f0, actions):
    states, variances = [f0], []
    for a in actions:
        mean, var = _dense_predict(model, states[-1][None], a[None])
        states.append(mean[0])
        variances.append(var[0])
    return torch.stack(states), torch.stack(variances)


def _planning_models(cfg, out):
    """The model that planned each iteration, refitted along the run's own chain of fits."""
    system, model, method, _ = build(cfg)
    data = {k: torch.from_numpy(v) for k, v in np.load(out / "data.npz").items()}
    f, fn = system.features(data["x"]), system.features(data["x_next"])
    for i in range(1, int(cfg.n_iter) + 1):
        before = data["iteration"] < i
        model.fit(f[before], data["u"][before], fn[before])
        now = data["iteration"] == i
        yield i, system, model, method, data["u"][now]


def _entropy(var):
    return float(0.5 * (torch.log(2 * math.pi * math.e * var)).sum())


@pytest.mark.parametrize("name", ["sepa", "glob", "iglob"])
def test_each_recorded_objective_matches_an_independent_formula(name, tmp_path):
    cfg = compose_cfg([f"method={name}", "n_iter=2"])
    records = run(cfg, output_dir=tmp_path)
    for (i, system, model, method, actions), record in zip(
            _planning_models(cfg, tmp_path), records, strict=True):
        plan, m = record.plan, method.M
        target = system.from_box(torch.tensor([plan["target"][n] for n in system.box_names],
                                              dtype=D))
        f_target = system.features(target)
        f0 = system.features(system.x0)
        states, _ = _dense_rollout(model, f0, actions[:m])
        q, r, qt = method.weights(system, model)
        err = states - f_target
        cost = float((err[:-1] ** 2 * q).sum() + (actions[:m] ** 2 * r).sum()
                     + (err[-1] ** 2 * qt).sum())  # eqs. 14, 18
        assert plan["steer/fval"] == pytest.approx(cost, rel=1e-6), i
        if name in ("sepa", "glob"):  # eqs. 10, 12 at (x*, u*): u* is the action after the steer
            _, var = _dense_predict(model, f_target[None], actions[m:m + 1])
            assert plan["entropy_target"] == pytest.approx(_entropy(var), rel=1e-7), i
        else:  # eq. 17 rolled out from features(x̄0) with the local actions
            _, var = _dense_rollout(model, f_target, actions[m:])
            assert plan["entropy_local"] == pytest.approx(_entropy(var), rel=1e-7), i


# -------------------------------------------------------------- the evaluation data
@pytest.mark.parametrize("system_name", ["cartpole", "reacher2", "reacher3"])
def test_one_step_samples_are_uniform_in_the_box_and_independent(system_name):
    cfg = compose_cfg([f"system={system_name}"], shrink=False)
    system, _, _, evaluator = build(cfg)
    q = system.box_of_features(evaluator.onestep_f).numpy()
    u = evaluator.onestep_u.numpy()
    lo, hi = system.box_low.numpy(), system.box_high.numpy()
    columns = [(n, q[:, i], lo[i], hi[i]) for i, n in enumerate(system.box_names)]
    columns += [(f"u{k}", u[:, k], system.u_min[k].item(), system.u_max[k].item())
                for k in range(system.d_u)]
    for name, values, a, b in columns:
        p = kstest(values, "uniform", args=(a, b - a)).pvalue
        assert p > 1e-3, f"{system_name}: {name} is not uniform in [{a}, {b}] (KS p = {p:.2g})"
    # states and actions are drawn independently: no correlation beyond sampling noise
    n = len(u)
    corr = np.corrcoef(np.concatenate([q, u], 1).T)[:q.shape[1], q.shape[1]:]
    assert np.abs(corr).max() < 4 / math.sqrt(n), corr


def test_long_term_windows_spread_over_every_trajectory():
    cfg = compose_cfg([], shrink=False)
    _, _, _, evaluator = build(cfg)
    starts = evaluator.longterm_starts
    ev = cfg.evaluation
    counts = torch.bincount(starts[:, 0], minlength=ev.n_trajectories)
    assert counts.tolist() == [ev.starts_per_trajectory] * ev.n_trajectories
    steps = starts[:, 1].double().numpy()
    last = ev.trajectory_length - ev.longterm_steps
    assert steps.min() >= 0 and steps.max() <= last
    # spread over each trajectory: the starts cover its first and its second half
    assert (steps < last / 2).any() and (steps > last / 2).any()
    p = kstest(steps, "uniform", args=(-0.5, last + 1)).pvalue
    assert p > 1e-3, p
