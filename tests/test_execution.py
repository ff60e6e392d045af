"""Closed-loop execution (glx.execution): the conditioned model, re-plans from the observed
state, their records and paths, refusals, and open loop left as it was."""

from __future__ import annotations

import copy

import numpy as np
import pytest
import torch
from conftest import ROLLOUT, compose_cfg, read_metrics
from test_contracts import _system_overrides
from tolerances import ulps

from glx.build import model_kwargs
from glx.errors import UsageError
from glx.execution import execute
from glx.methods.base import Method, Proposal
from glx.models import ExactGPModel, SparseGPModel
from glx.models.sgpr import SparseFit
from glx.outputs import PATHS
from glx.run import run
from glx.systems import CartPole, DoubleIntegrator

D = torch.float64
METHODS = ["random", "sepa", "info", "glob", "iglob", "reach", "mi", "greedy", "rhc", "opax",
           "imspe"]


@pytest.mark.parametrize("cls, kw", [(ExactGPModel, {}), (ExactGPModel, {"target": "delta"}),
                                     (SparseGPModel, {"n_inducing": 30}),
                                     (SparseGPModel, {"n_inducing": 200})])
def test_conditioning_is_the_posterior_on_all_the_data_with_the_hyperparameters_held(cls, kw):
    """The block update of the factors (or the sparse posterior's rebuild) against a model
    built afresh on every transition with the same hyperparameters; the original model is
    left as it was."""
    system = CartPole()
    gen = torch.Generator().manual_seed(0)
    a = system.sample_actions(90, gen)
    f = system.features(system.rollout(a))
    model = cls(**model_kwargs(system), noise_bounds=(1e-4, 0.1), **kw)
    model.fit(f[:80], a[:80], f[1:81])
    x, u = system.features(system.sample_states(20, gen)), system.sample_actions(20, gen)
    before = model.predict(x, u)
    conditioned = model.condition(f[80:90], a[80:90], f[81:91])
    ref = copy.copy(model)
    ref._data = conditioned._data
    hyper = (model.lengthscale, model.outputscale, model.noise)
    ref._set_hyperparameters(SparseFit(hyper, model.inducing if model.n_train > getattr(
        model, "n_inducing", 10**9) else None) if cls is SparseGPModel else hyper)
    # two factorisations of one K (condition number up to ~1e8 at the noise floor 1e-4):
    # measured within 3e-8 of each other here; conditioning itself moves them by ~1
    for a_, b_ in zip(conditioned.predict(x, u), ref.predict(x, u), strict=True):
        torch.testing.assert_close(a_, b_, rtol=1e-6, atol=1e-6)
    assert conditioned.n_train == 90 and model.n_train == 80
    for a_, b_ in zip(model.predict(x, u), before, strict=True):
        assert torch.equal(a_, b_)
    # the new data count: near them the variance falls
    v_before = model.predict(f[80:90], a[80:90])[1]
    v_after = conditioned.predict(f[80:90], a[80:90])[1]
    assert bool((v_after <= v_before + 1e-12).all()) and float((v_after < v_before).float()
                                                                .mean()) > 0.5


def test_open_loop_is_replan_every_the_rollout_length(small_cfg, tmp_path):
    """replan_every at or past the rollout length is open loop: the same records and data
    as leaving it unset."""
    a = run(small_cfg("method=iglob", "n_iter=1"), output_dir=tmp_path / "a")
    b = run(small_cfg("method=iglob", "n_iter=1", f"execution.replan_every={ROLLOUT}"),
            output_dir=tmp_path / "b")
    assert a[0].onestep_rmse == b[0].onestep_rmse and "replans" not in b[0].plan
    da, db = np.load(tmp_path / "a" / "data.npz"), np.load(tmp_path / "b" / "data.npz")
    assert all(np.array_equal(da[k], db[k]) for k in da.files)


def test_closed_loop_replans_from_the_observed_state_and_records_each(small_cfg, tmp_path):
    records = run(small_cfg("method=sepa", "n_iter=2", "execution.replan_every=5"),
                  output_dir=tmp_path)
    lines = read_metrics(tmp_path / "metrics.jsonl")
    for r, line in zip(records, lines, strict=True):
        assert r.execute["steps"] == ROLLOUT and r.plan["replan/count"] == 2  # at 5 and 10
        assert [p["step"] for p in line["plan"]["replans"]] == [5, 10]
        assert all("steer/fval" in p for p in line["plan"]["replans"])
    paths = np.load(tmp_path / PATHS)
    assert paths["replan_iteration"].tolist() == [1, 1, 2, 2]
    assert paths["replan_step"].tolist() == [5, 10, 5, 10]
    data = np.load(tmp_path / "data.npz")
    it1 = data["iteration"] == 1
    # each re-plan starts where the system was observed (cart-pole: box = state up to the
    # angle's wrap to [-pi, pi), an ulp or two)
    tol = ulps(np.pi, 4)
    np.testing.assert_allclose(paths["replan_start"][0], data["x"][it1][5], rtol=0, atol=tol)
    np.testing.assert_allclose(paths["replan_planned"][0, 0], data["x"][it1][5], rtol=0,
                               atol=tol)


def test_greedy_replans_every_step_whatever_the_setting(small_cfg, tmp_path):
    records = run(small_cfg("method=greedy", "n_iter=1"), output_dir=tmp_path)
    assert records[0].plan["replan/count"] == ROLLOUT - 1


@pytest.mark.parametrize("method", METHODS)
@pytest.mark.parametrize("model", ["exact_gp", "sgpr"])
def test_every_method_runs_closed_loop_on_either_model(method, model, small_cfg, tmp_path):
    extra = ["model.n_inducing=10"] if model == "sgpr" else []
    records = run(small_cfg(f"method={method}", f"model={model}", *extra, "n_iter=1",
                            "execution.replan_every=4"), output_dir=tmp_path)
    assert records[0].execute["steps"] == ROLLOUT
    expected = ROLLOUT - 1 if method == "greedy" else 2
    assert records[0].plan["replan/count"] == expected


@pytest.mark.parametrize("system_name", ["cartpole", "reacher2", "reacher3", "mjcf", "dmc",
                                         "double_integrator"])
def test_closed_loop_runs_on_every_system(system_name, tmp_path):
    cfg = compose_cfg([*_system_overrides(system_name, tmp_path), "method=iglob", "n_iter=1",
                       "execution.replan_every=6"])
    records = run(cfg, output_dir=tmp_path / "run")
    assert records[0].plan["replan/count"] == 1 and records[0].execute["steps"] == ROLLOUT


def test_closed_loop_is_refused_for_a_model_it_cannot_condition(small_cfg, tmp_path,
                                                                monkeypatch):
    from glx.models.base import DynamicsModel

    monkeypatch.setattr(ExactGPModel, "condition", DynamicsModel.condition)
    with pytest.raises(UsageError, match="cannot be conditioned on new transitions"):
        run(small_cfg("method=iglob", "execution.replan_every=4"), output_dir=tmp_path)
    with pytest.raises(UsageError, match="execution.replan_every must be null or an integer"):
        run(small_cfg("method=iglob", "execution.replan_every=0"), output_dir=tmp_path)
    # greedy re-plans every step whatever execution.replan_every says: refused as well
    with pytest.raises(UsageError, match="method=greedy .* cannot be conditioned"):
        run(small_cfg("method=greedy"), output_dir=tmp_path)
    assert not (tmp_path / "metrics.jsonl").exists()


class Scripted(Method):
    """Opening actions all 0.1, the k-th re-plan's all 0.1 (k + 1); a numerical failure
    where asked (the opening, or the re-plan at a given step)."""

    label, family, order = "scripted", "baseline", 99

    def __init__(self, *, rollout_length, fail_open=False, fail_at=()):
        super().__init__(rollout_length=rollout_length)
        self.fail_open, self.fail_at, self.steps = fail_open, set(fail_at), []

    def propose(self, model, system, generator):
        if self.fail_open:
            raise torch.linalg.LinAlgError("scripted opening failure")
        return Proposal(actions=torch.full((self.rollout_length, system.d_u), 0.1, dtype=D))

    def replan(self, model, system, generator, situation):
        self.steps.append(situation.step)
        if situation.step in self.fail_at:
            raise torch.linalg.LinAlgError("scripted re-plan failure")
        value = 0.1 * (len(self.steps) + 1)
        return Proposal(actions=torch.full((situation.steps_left, system.d_u), value, dtype=D))


def _fitted_double_integrator():
    system = DoubleIntegrator()
    gen = torch.Generator().manual_seed(0)
    a = system.sample_actions(20, gen)
    f = system.features(system.rollout(a))
    model = ExactGPModel(**model_kwargs(system), noise_bounds=(1e-4, 0.1))
    model.fit(f[:-1], a, f[1:])
    return system, model, gen


def test_the_executed_actions_after_a_replan_are_the_replans():
    system, model, gen = _fitted_double_integrator()
    method = Scripted(rollout_length=12)
    out = execute(method, model, system, gen, replan_every=5)
    assert method.steps == [5, 10]
    expected = [0.1] * 5 + [0.1 * 2] * 5 + [0.1 * 3] * 2  # as the method computes them
    np.testing.assert_allclose(out.actions[:, 0].numpy(), expected, rtol=0, atol=0)
    assert [r[0] for r in out.replans] == [5, 10] and out.plan["replan/count"] == 2


def test_a_failed_opening_plan_runs_its_random_actions_open_loop():
    system, model, gen = _fitted_double_integrator()
    method = Scripted(rollout_length=12, fail_open=True)
    out = execute(method, model, system, gen, replan_every=5)
    assert method.steps == [] and "fallback" in out.plan and "replans" not in out.plan
    assert out.actions.shape == (12, system.d_u)
    torch.testing.assert_close(out.actions, system.clip(out.proposal.actions), rtol=0, atol=0)


def test_a_failed_replan_keeps_the_previous_plans_rest():
    system, model, gen = _fitted_double_integrator()
    method = Scripted(rollout_length=12, fail_at={5})
    out = execute(method, model, system, gen, replan_every=5)
    # the re-plan at 5 fails: steps 5-9 keep the opening's 0.1; the one at 10 succeeds
    expected = [0.1] * 10 + [0.1 * 3] * 2
    np.testing.assert_allclose(out.actions[:, 0].numpy(), expected, rtol=0, atol=0)
    assert "fallback" in out.plan["replans"][0] and "fallback" not in out.plan["replans"][1]


def test_a_failed_conditioning_runs_the_rest_of_the_plan_open_loop(monkeypatch):
    system, model, gen = _fitted_double_integrator()

    def fail(*args, **kwargs):
        raise torch.linalg.LinAlgError("scripted conditioning failure")

    monkeypatch.setattr(ExactGPModel, "condition", fail)
    method = Scripted(rollout_length=12)
    out = execute(method, model, system, gen, replan_every=5)
    assert method.steps == [] and "conditioning at step 5" in out.plan["replan/fallback"]
    np.testing.assert_allclose(out.actions[:, 0].numpy(), [0.1] * 12, rtol=0, atol=0)
