"""The base classes' contracts, for every option in conf/system/ and conf/method/.

In the spirit of dm_control's suite test: every registered component, built from
the real config tree, is held to the same checks (shapes, finiteness,
determinism, box round trips, bounds, action counts).
"""

from __future__ import annotations

import pytest
import torch
from conftest import CONF, compose_cfg
from tolerances import ulps

from glx.build import build

D = torch.float64
SYSTEMS = sorted(p.stem for p in (CONF / "system").glob("*.yaml"))
METHODS = sorted(p.stem for p in (CONF / "method").glob("*.yaml"))


def _system_overrides(name: str, tmp_path) -> list[str]:
    overrides = [f"system={name}"]
    if name == "mjcf":  # needs a model file: the test pendulum
        from test_mujoco import write_pendulum
        overrides.append(f"system.xml_path={write_pendulum(tmp_path)}")
    if name == "dmc":  # needs a suite task
        overrides.append("system.task=cartpole/swingup")
    return overrides


@pytest.fixture(params=SYSTEMS)
def system(request, tmp_path):
    return build(compose_cfg(_system_overrides(request.param, tmp_path))).system


def _box_samples(system, n: int, seed: int = 0) -> torch.Tensor:
    """Box coordinates strictly inside the box (angles away from the ±pi seam)."""
    gen = torch.Generator().manual_seed(seed)
    lo, hi = system.box_low, system.box_high
    margin = 0.01 * (hi - lo)
    return lo + margin + (hi - lo - 2 * margin) * torch.rand(n, len(lo), generator=gen, dtype=D)


def test_sizes_and_names(system):
    assert len(system.state_names) == system.d_x == system.x0.numel()
    assert len(system.feature_names) == system.d_f
    assert len(set(system.state_names)) == system.d_x
    assert system.u_min.shape == system.u_max.shape == (system.d_u,)
    assert bool((system.u_min < system.u_max).all()) and system.dt > 0
    assert set(system.grid_dims) <= set(system.box_names)
    assert set(system.invariant_features) <= set(system.feature_names)


def test_step_is_batched_finite_and_deterministic(system):
    gen = torch.Generator().manual_seed(1)
    x = system.from_box(_box_samples(system, 7))
    u = system.sample_actions(7, gen)
    nxt = system.step(x, u)
    assert nxt.shape == (7, system.d_x) and nxt.dtype == D
    assert bool(torch.isfinite(nxt).all())
    assert torch.equal(nxt, system.step(x, u))
    # one row at a time gives the batch's answer, up to the few ulps by which vectorised
    # and scalar sin/cos (the states' encoding, the cart-pole's RK4) may round apart,
    # 64 ulps of the state's size over a step's sub-steps
    tol = ulps(max(1.0, float(nxt.abs().max())), 64)
    torch.testing.assert_close(system.step(x[2:3], u[2:3]), nxt[2:3], rtol=0, atol=tol)
    # actions beyond the bounds act as the bounds
    big = system.u_max.expand(7, -1) * 10
    torch.testing.assert_close(system.step(x, big), system.step(x, system.u_max.expand(7, -1)))


def test_step_and_rollout_take_one_state_as_well_as_a_batch(system):
    gen = torch.Generator().manual_seed(4)
    x = system.from_box(_box_samples(system, 3))
    u = system.sample_actions(3, gen)
    batch = system.step(x, u)
    one = system.step(x[1], u[1])  # `d_x`, `d_u` -> `d_x`
    assert one.shape == (system.d_x,)
    tol = ulps(max(1.0, float(batch.abs().max())), 64)  # one row vs a batch, as above
    torch.testing.assert_close(one, batch[1], rtol=0, atol=tol)
    assert system.step(system.x0, system.u_max).shape == (system.d_x,)
    # a rollout from one start state `d_x`: one sequence, or every sequence of a batch
    actions = system.sample_actions(4, gen)
    from_x = system.rollout(actions, x[1])
    assert from_x.shape == (5, system.d_x) and torch.equal(from_x[0], x[1])
    tol = ulps(max(1.0, float(from_x.abs().max())), 64)
    torch.testing.assert_close(from_x[1], system.step(x[1], actions[0]), rtol=0, atol=tol)
    both = system.rollout(torch.stack([actions, actions]), x[1])
    assert both.shape == (2, 5, system.d_x)
    torch.testing.assert_close(both[1], from_x, rtol=0, atol=tol)
    torch.testing.assert_close(system.rollout(actions, x[1:2]), from_x, rtol=0, atol=0)
    # mixed or wrong shapes are refused by name, not an IndexError deep inside
    for bad in [(x, u[0]), (x[0], u), (x[:, :-1], u), (x[0], u[0, :0])]:
        with pytest.raises(ValueError, match="step takes a state `d_x` and an action `d_u`"):
            system.step(*bad)
    with pytest.raises(ValueError, match="rollout takes actions"):
        system.rollout(actions, x)  # one sequence, three starts


def test_box_round_trip_and_features(system):
    q = _box_samples(system, 50)
    x = system.from_box(q)
    assert x.shape == (50, system.d_x)
    # box -> state -> box: atan2 of cos/sin, and Reacher-v2's velocities through a solve
    # with J(θ), whose condition number near the singular set amplifies the rounding;
    # measured here at most 4.4e-16 over every system, 1e-9 a wide margin
    torch.testing.assert_close(system.to_box(x), q, rtol=0, atol=1e-9)
    f = system.features(x)
    assert f.shape == (50, system.d_f) and bool(torch.isfinite(f).all())
    lo, hi = system.feature_bounds()
    assert bool(((f >= lo - 1e-9) & (f <= hi + 1e-9)).all())
    scale = system.normalising_scale([0])
    assert scale.shape == (system.d_f,) and torch.isinf(scale[0])
    assert bool((scale[1:] > 0).all()) and bool(torch.isfinite(scale[1:]).all())


def test_sampled_states_lie_in_the_box(system):
    x = system.sample_states(200, torch.Generator().manual_seed(2))
    q = system.to_box(x)
    assert x.shape == (200, system.d_x)
    assert bool(((q >= system.box_low - 1e-9) & (q <= system.box_high + 1e-9)).all())
    u = system.sample_actions(200, torch.Generator().manual_seed(2))
    assert bool(((u >= system.u_min) & (u <= system.u_max)).all())


def test_rollout_starts_at_x0_and_chains_steps(system):
    gen = torch.Generator().manual_seed(3)
    actions = system.sample_actions(6, gen)
    states = system.rollout(actions)
    assert states.shape == (7, system.d_x)
    assert torch.equal(states[0], system.x0)
    torch.testing.assert_close(states[1], system.step(system.x0[None], actions[:1])[0],
                               rtol=0, atol=ulps(max(1.0, float(states.abs().max())), 64))
    batch = system.rollout(torch.stack([actions, actions]))
    assert batch.shape == (2, 7, system.d_x) and torch.equal(batch[0], batch[1])
    assert torch.equal(batch[0], states)
    # x0 is in the box, so the initial data lie in the grid
    q0 = system.to_box(system.x0)
    assert bool(((q0 >= system.box_low) & (q0 <= system.box_high)).all())


@pytest.mark.parametrize("method", METHODS)
@pytest.mark.parametrize("system_name", SYSTEMS)
def test_every_method_on_every_system(method, system_name, tmp_path):
    """Action count, bounds, finiteness and determinism of one proposal."""
    cfg = compose_cfg([*_system_overrides(system_name, tmp_path), f"method={method}",
                       "planner.maxiter=5"])
    system, model, meth, _ = build(cfg)
    assert meth.rollout_length == cfg.rollout_length
    gen = torch.Generator().manual_seed(0)
    actions = system.sample_actions(int(cfg.rollout_length), gen)
    f = system.features(system.rollout(actions))
    model.fit(f[:-1], actions, f[1:])
    proposals = [meth.propose(model, system, torch.Generator().manual_seed(5)) for _ in range(2)]
    a = proposals[0].actions
    assert a.shape == (cfg.rollout_length, system.d_u)
    assert bool(torch.isfinite(a).all())
    assert bool(((a >= system.u_min) & (a <= system.u_max)).all())
    assert torch.equal(a, proposals[1].actions)
    if proposals[0].target is not None:
        assert proposals[0].target.shape == (system.d_x,)
        assert torch.equal(proposals[0].target, proposals[1].target)


@pytest.mark.parametrize("rollout_length", [20, 100])
@pytest.mark.parametrize("method", METHODS)
@pytest.mark.parametrize("system_name", ["cartpole", "reacher3"])
def test_any_rollout_length_runs_every_method(method, system_name, rollout_length, tmp_path):
    """``rollout_length`` alone sets every method's horizons (none is stored per system):
    one iteration of the loop runs and executes that many actions."""
    from glx.run import run

    cfg = compose_cfg([f"system={system_name}", f"method={method}", "n_iter=1",
                       f"rollout_length={rollout_length}", "planner.maxiter=3",
                       "planner.lm_maxiter=3"])
    (record,) = run(cfg, tmp_path)
    assert record.n_samples == 2 * rollout_length and record.execute["steps"] == rollout_length
