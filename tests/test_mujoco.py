"""MuJoCo systems: step vs hand-stepped MuJoCo, fixed point, bounded speeds, encodings."""

from __future__ import annotations

import math
from pathlib import Path

import mujoco
import numpy as np
import pytest
import torch
from tolerances import ulps

from glx.run import run
from glx.systems import MjcfSystem, Reacher2
from glx.systems.physics import resolve_xml

D = torch.float64
PENDULUM = """
<mujoco model="pendulum">
  <option timestep="0.02" integrator="RK4"/>
  <worldbody>
    <body name="pole" pos="0 0 1">
      <joint name="hinge" type="hinge" axis="0 1 0" damping="0.05"/>
      <geom type="capsule" fromto="0 0 0 0 0 -0.5" size="0.03" mass="1"/>
    </body>
  </worldbody>
  <actuator><motor joint="hinge" ctrlrange="-1 1" ctrllimited="true" gear="1"/></actuator>
</mujoco>
"""


def write_pendulum(folder: Path) -> Path:
    path = Path(folder) / "pendulum.xml"
    path.write_text(PENDULUM)
    return path


def _systems():
    return {"reacher2": Reacher2(), "reacher3": MjcfSystem(xml_path="reacher3")}


def _hand_step(xml: Path, qpos, qvel, u, frame_skip=1):
    m = mujoco.MjModel.from_xml_path(str(xml))
    d = mujoco.MjData(m)
    d.qpos[:], d.qvel[:], d.ctrl[:] = qpos, qvel, u
    for _ in range(frame_skip):
        mujoco.mj_step(m, d)
    return d.qpos.copy(), d.qvel.copy(), m, d


@pytest.mark.parametrize("name", ["reacher2", "reacher3"])
def test_step_matches_hand_stepped_mujoco(name):
    sys = _systems()[name]
    rng = np.random.default_rng(0)
    for _ in range(5):
        qpos = rng.uniform(-2.5, 2.5, sys.sim.model.nq)
        qpos[1] = rng.choice([-1, 1]) * rng.uniform(0.5, 2.5)  # away from θ2 = 0
        qvel = rng.uniform(-5, 5, sys.sim.model.nv)
        u = rng.uniform(-0.3, 0.3, sys.sim.model.nu)  # partly outside the bounds
        qn, vn, m, d = _hand_step(sys.xml_path, qpos, qvel, np.clip(u, -0.2, 0.2))
        x = sys.encode(qpos[None], qvel[None])
        ours = sys.step(x, torch.from_numpy(u)[None])[0]
        h = np.ones(sys.sim.model.nq, dtype=bool)
        expected = [np.cos(qn[h]), np.sin(qn[h])]
        if name == "reacher2":
            jacp = np.zeros((3, m.nv))
            site = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SITE, "fingertip")
            mujoco.mj_forward(m, d)
            mujoco.mj_jacSite(m, d, jacp, None, site)
            expected.append(jacp[:2] @ vn)
        else:
            expected.append(vn)
        # the same MuJoCo step; the fingertip velocity through MuJoCo's Jacobian and glx's
        # own (identical up to a few ulps of |v| <= 25): 1e-9, far below a wrong geometry
        np.testing.assert_allclose(ours.numpy(), np.concatenate(expected), atol=1e-9)


def test_reacher2_geometry_and_velocity_is_the_fingertip_velocity():
    sys = Reacher2()
    assert sys.state_names == ("cos_joint0", "cos_joint1", "sin_joint0", "sin_joint1",
                               "vx", "vy")
    assert sys.dt == 0.01 and torch.equal(sys.u_max, torch.tensor([0.2, 0.2], dtype=D))
    assert sys.sim.model.opt.integrator == mujoco.mjtIntegrator.mjINT_RK4
    # analytic Jacobian of a planar arm with links 0.1 and 0.11 (to the fingertip)
    q = np.array([[0.3, 1.1]])
    j = sys.jacobian(q)[0]
    s1, c1 = math.sin(0.3), math.cos(0.3)
    s12, c12 = math.sin(1.4), math.cos(1.4)
    expected = np.array([[-0.1 * s1 - 0.11 * s12, -0.11 * s12],
                         [0.1 * c1 + 0.11 * c12, 0.11 * c12]])
    np.testing.assert_allclose(j, expected, atol=ulps(0.21, 8))  # sums of two sin/cos terms
    assert np.allclose(sys.sim.model.dof_armature, 1) and np.allclose(sys.sim.model.dof_damping, 1)
    assert np.allclose(sys.sim.model.actuator_gear[:, 0], 200)


@pytest.mark.parametrize("name", ["reacher2", "reacher3"])
def test_x0_is_a_fixed_point_under_zero_action(name):
    sys = _systems()[name]
    x = sys.rollout(torch.zeros(50, sys.d_u, dtype=D))
    assert torch.allclose(x, sys.x0.expand_as(x), atol=ulps(1, 64))  # identical here
    assert torch.allclose(sys.step(sys.x0[None], torch.zeros(1, sys.d_u, dtype=D))[0], sys.x0)


@pytest.mark.parametrize("name", ["reacher2", "reacher3"])
def test_velocities_stay_bounded_under_bounded_torques(name):
    sys = _systems()[name]
    gen = torch.Generator().manual_seed(0)
    # bang-bang actions: the worst case for speed; terminal speed gear*ctrl/damping = 40
    actions = torch.sign(sys.sample_actions(500, gen)) * sys.u_max
    qpos, qvel = sys.decode(sys.x0[None])
    peak = 0.0
    for u in actions.numpy():
        qpos, qvel = sys.sim.step(qpos, qvel, u[None])
        peak = max(peak, float(np.abs(qvel).max()))
    assert np.isfinite(peak) and peak <= 40.0 + 1e-6


@pytest.mark.parametrize("name", ["reacher2", "reacher3"])
def test_encode_decode_round_trip_away_from_singularity(name):
    sys = _systems()[name]
    rng = np.random.default_rng(1)
    qpos = rng.uniform(-3, 3, (20, sys.sim.model.nq))
    qpos[:, 1] = np.sign(qpos[:, 1]) * np.clip(np.abs(qpos[:, 1]), 0.3, 2.8)
    qvel = rng.uniform(-8, 8, (20, sys.sim.model.nv))
    q2, v2 = sys.decode(sys.encode(qpos, qvel))
    # atan2 of the encoded cos/sin, and the joint speeds through a solve with J(θ) away
    # from its singular set (θ2 in [0.3, 2.8]: condition number below 1e3)
    np.testing.assert_allclose(q2, qpos, atol=ulps(3, 64))
    np.testing.assert_allclose(v2, qvel, atol=ulps(8, 1e3 * 64))
    x = sys.encode(qpos, qvel)
    torch.testing.assert_close(sys.from_box(sys.to_box(x)), x)


def test_reacher2_singular_state_decodes_without_nan():
    sys = Reacher2()
    x = sys.encode(np.array([[0.4, 0.0]]), np.array([[2.0, -1.0]]))  # stretched arm
    qpos, qvel = sys.decode(x)
    assert np.all(np.isfinite(qvel))
    # the decoded joint velocity reproduces the fingertip velocity
    np.testing.assert_allclose(sys.encode(qpos, qvel).numpy(), x.numpy(), atol=1e-9)


def test_reacher2_evaluation_states_cover_the_papers_box():
    sys = Reacher2()
    x = sys.sample_states(2000, torch.Generator().manual_seed(0))
    q = sys.to_box(x)
    assert x.shape == (2000, 6)
    assert bool(((q >= sys.box_low - 1e-9) & (q <= sys.box_high + 1e-9)).all())
    # uniform in (θ1, θ2, vx, vy): about half of each speed beyond half the box
    for dim in (2, 3):
        assert 0.45 < float((q[:, dim].abs() > 7.5).double().mean()) < 0.55
        assert 0.45 < float((q[:, dim] > 0).double().mean()) < 0.55  # both signs
    # the joint velocities solve J θ̇ = v exactly and stay below the cap; the
    # redrawn share (draws near the singular set) is reported
    qpos, qvel = sys.decode(x)
    assert np.abs(qvel).max() <= sys.joint_speed_cap * (1 + 1e-9)
    np.testing.assert_allclose(sys.encode(qpos, qvel).numpy(), x.numpy(), atol=1e-9)
    assert 0.02 < sys.redrawn_fraction < 0.12
    assert torch.isfinite(sys.step(x, sys.sample_actions(2000, torch.Generator()))).all()


def test_mjcf_loads_a_user_pendulum_and_runs_a_shrunk_loop(tmp_path, small_cfg):
    xml = write_pendulum(tmp_path)
    sys = MjcfSystem(xml_path=str(xml), frame_skip=2)
    assert sys.state_names == ("cos_hinge", "sin_hinge", "hinge_dot")
    assert sys.dt == pytest.approx(0.04)
    assert torch.equal(sys.u_min, torch.tensor([-1.0], dtype=D))
    records = run(small_cfg("system=mjcf", f"system.xml_path={xml}", "method=iglob",
                            "system.frame_skip=2"), output_dir=tmp_path / "run")
    assert len(records) == 2
    assert all(math.isfinite(r.onestep_rmse["hinge_dot"]) for r in records)
    assert records[-1].exploration_ratio > 0


def test_mjcf_rejects_bad_models(tmp_path):
    with pytest.raises(FileNotFoundError, match="nope.xml"):
        resolve_xml("nope.xml")
    free = tmp_path / "free.xml"
    free.write_text('<mujoco><worldbody><body><freejoint/><geom size="0.1"/></body>'
                    '</worldbody><actuator/></mujoco>')
    with pytest.raises(ValueError, match="hinge and slide joints only"):
        MjcfSystem(xml_path=str(free))
    unlimited = tmp_path / "unlimited.xml"
    unlimited.write_text(PENDULUM.replace(' ctrlrange="-1 1" ctrllimited="true"',
                                          ' ctrllimited="false"'))
    with pytest.raises(ValueError, match="ctrlrange"):
        MjcfSystem(xml_path=str(unlimited))
    filtered = tmp_path / "filtered.xml"
    filtered.write_text(PENDULUM.replace("<motor ", '<general dyntype="filter" dynprm="0.1" ')
                        .replace('gear="1"/>', 'gear="1"/>'.replace("/>", "/>")))
    with pytest.raises(ValueError, match="internal state"):
        MjcfSystem(xml_path=str(filtered))


# gym's reacher.xml arm, written from its published values (the target and the arena
# left out, which do not touch the arm: no contacts), with the paper's ctrlrange
GYM_REACHER_ARM = """
<mujoco model="reacher">
  <compiler angle="radian" inertiafromgeom="true"/>
  <default>
    <joint armature="1" damping="1" limited="true"/>
    <geom contype="0" friction="1 0.1 0.1" rgba="0.7 0.7 0 1"/>
  </default>
  <option gravity="0 0 -9.81" integrator="RK4" timestep="0.01"/>
  <worldbody>
    <body name="body0" pos="0 0 .01">
      <geom fromto="0 0 0 0.1 0 0" name="link0" size=".01" type="capsule"/>
      <joint axis="0 0 1" limited="false" name="joint0" pos="0 0 0" type="hinge"/>
      <body name="body1" pos="0.1 0 0">
        <joint axis="0 0 1" limited="true" name="joint1" pos="0 0 0" range="-3.0 3.0"
               type="hinge"/>
        <geom fromto="0 0 0 0.1 0 0" name="link1" size=".01" type="capsule"/>
        <body name="fingertip" pos="0.11 0 0">
          <geom contype="0" name="fingertip" pos="0 0 0" size=".01" type="sphere"/>
        </body>
      </body>
    </body>
  </worldbody>
  <actuator>
    <motor ctrllimited="true" ctrlrange="-0.2 0.2" gear="200.0" joint="joint0"/>
    <motor ctrllimited="true" ctrlrange="-0.2 0.2" gear="200.0" joint="joint1"/>
  </actuator>
</mujoco>
"""


def test_reacher2_one_step_map_is_gyms_arm():
    """glx's Reacher-v2 steps exactly as gym's arm (one MuJoCo step per action)."""
    sys_ = Reacher2()
    gym = mujoco.MjModel.from_xml_string(GYM_REACHER_ARM)
    d = mujoco.MjData(gym)
    tip = mujoco.mj_name2id(gym, mujoco.mjtObj.mjOBJ_BODY, "fingertip")
    # MuJoCo's mass of one geom from its density in two models: a few roundings
    assert sys_.sim.model.body_mass[-1] == pytest.approx(gym.body_mass[tip], rel=ulps(1, 64))
    rng = np.random.default_rng(3)
    for _ in range(10):
        qpos = np.array([rng.uniform(-3, 3), rng.choice([-1, 1]) * rng.uniform(0.3, 2.8)])
        qvel, u = rng.uniform(-20, 20, 2), rng.uniform(-0.3, 0.3, 2)
        mujoco.mj_resetData(gym, d)
        d.qpos[:], d.qvel[:], d.ctrl[:] = qpos, qvel, np.clip(u, -0.2, 0.2)
        mujoco.mj_step(gym, d)
        mujoco.mj_forward(gym, d)  # kinematics at the new state
        jacp = np.zeros((3, 2))
        mujoco.mj_jacBodyCom(gym, d, jacp, None, tip)  # the sphere's centre is the body's
        expected = np.concatenate([np.cos(d.qpos), np.sin(d.qpos), jacp[:2] @ d.qvel])
        ours = sys_.step(sys_.encode(qpos[None], qvel[None]), torch.from_numpy(u)[None])[0]
        # the same step of the same arm in two models (MuJoCo's own Jacobian against
        # glx's): a few ulps of |v| <= 50 here; 1e-9 far below a wrong geometry (1e-3)
        np.testing.assert_allclose(ours.numpy(), expected, rtol=0, atol=1e-9)


# ------------------------------------------------ defaults that mean something
def test_velocity_limits_are_estimated_from_bang_bang_rollouts(tmp_path):
    xml = write_pendulum(tmp_path)
    sys = MjcfSystem(xml_path=str(xml))
    (limit,) = sys.estimated.values()
    assert float(sys.box_high[sys.box_names.index("hinge_dot")]) == limit
    assert float(sys.box_low[sys.box_names.index("hinge_dot")]) == -limit
    # an independent bang-bang rollout (other switching times, hand-stepped MuJoCo)
    # stays inside the estimate, and its top speed is within the margin of it
    m = mujoco.MjModel.from_xml_path(str(xml))
    d = mujoco.MjData(m)
    rng, top = np.random.default_rng(123), 0.0
    for _ in range(8):
        mujoco.mj_resetData(m, d)
        sign = 1.0
        for _ in range(200):
            if rng.random() < 0.1:
                sign = -sign
            d.ctrl[:] = sign
            mujoco.mj_step(m, d)
            top = max(top, abs(float(d.qvel[0])))
    assert top < limit < 3 * top
    # a given limit is used as given
    assert MjcfSystem(xml_path=str(xml), velocity_limit=2.0).estimated is None


def test_the_estimate_is_written_into_config_yaml_and_resumes(small_cfg, tmp_path):
    from omegaconf import OmegaConf
    xml = write_pendulum(tmp_path)
    args = ["system=mjcf", f"system.xml_path={xml}", "method=random"]
    run(small_cfg(*args, "n_iter=1"), output_dir=tmp_path / "run")
    saved = OmegaConf.load(tmp_path / "run" / "config.yaml").system.velocity_limit
    assert dict(saved) == MjcfSystem(xml_path=str(xml)).estimated
    records = run(small_cfg(*args, "n_iter=2", "resume=true"), output_dir=tmp_path / "run")
    assert [r.iteration for r in records] == [1, 2]


def test_a_box_dimension_no_rollout_reaches_is_warned_about(tmp_path, caplog):
    xml = write_pendulum(tmp_path)
    with caplog.at_level("WARNING", logger="glx"):
        sys = MjcfSystem(xml_path=str(xml), velocity_limit=1000.0)
    assert [u[0] for u in sys.unreached] == ["hinge_dot"]
    assert "hinge_dot" in caplog.text and "no method may go" in caplog.text
    caplog.clear()
    with caplog.at_level("WARNING", logger="glx"):
        assert MjcfSystem(xml_path=str(xml)).unreached == []
    assert "no method" not in caplog.text


ARM_WITH_TARGET = """
<mujoco model="arm">
  <option timestep="0.01"/>
  <worldbody>
    <body name="arm" pos="0 0 0">
      <joint name="shoulder" type="hinge" axis="0 0 1" damping="0.1"/>
      <geom type="capsule" fromto="0 0 0 0.2 0 0" size="0.02" mass="0.5"/>
    </body>
    <body name="target" pos="0.1 0.1 0">
      <joint name="target_x" type="slide" axis="1 0 0" limited="true" range="-.3 .3"/>
      <joint name="target_y" type="slide" axis="0 1 0" limited="true" range="-.3 .3"/>
      <geom type="sphere" size="0.01" contype="0" conaffinity="0" mass="0.01"/>
    </body>
  </worldbody>
  <actuator><motor joint="shoulder" ctrlrange="-1 1" ctrllimited="true"/></actuator>
</mujoco>
"""


def test_excluded_joints_leave_the_state_and_are_held_at_x0(tmp_path):
    xml = tmp_path / "arm.xml"
    xml.write_text(ARM_WITH_TARGET)
    qpos0 = [0.3, 0.2, -0.1]
    full = MjcfSystem(xml_path=str(xml), x0_qpos=qpos0, velocity_limit=5.0)
    arm = MjcfSystem(xml_path=str(xml), x0_qpos=qpos0, velocity_limit=5.0,
                     exclude_joints=["target_x", "target_y"])
    assert arm.state_names == ("cos_shoulder", "sin_shoulder", "shoulder_dot")
    assert arm.box_names == ("shoulder", "shoulder_dot")
    gen = torch.Generator().manual_seed(0)
    x, u = arm.sample_states(20, gen), arm.sample_actions(20, gen)
    # a step from a kept state = a hand step of the full model with the target at x0
    qpos, qvel = arm.decode(x)
    assert np.allclose(qpos[:, 1:], [0.2, -0.1]) and np.allclose(qvel[:, 1:], 0.0)
    for b in range(3):
        qn, vn, _, _ = _hand_step(xml, qpos[b], qvel[b], u[b].numpy())
        expected = full.encode(qn[None], vn[None])[0]
        torch.testing.assert_close(arm.step(x[b:b + 1], u[b:b + 1])[0],
                                   expected[[0, 1, 4]], rtol=0,
                                   atol=ulps(max(1.0, float(expected.abs().max())), 64))
    states = arm.rollout(arm.sample_actions(30, gen))
    assert states.shape == (31, 3) and torch.isfinite(states).all()
    with pytest.raises(ValueError, match=r"no joints \['nope'\] in the model"):
        MjcfSystem(xml_path=str(xml), exclude_joints=["nope"])
    with pytest.raises(ValueError, match="leaves no joint"):
        MjcfSystem(xml_path=str(xml), exclude_joints=["shoulder", "target_x", "target_y"])


def test_reacher2_test_trajectories_start_where_the_arm_can_be():
    sys = Reacher2()
    states, actions = sys.test_trajectories(6, 20, seed=3)
    assert torch.equal(states[0, 0], sys.x0)
    qpos, qvel = sys.decode(states[1:, 0])
    assert np.abs(qvel).max() <= sys.start_speed * (1 + 1e-6)
    assert np.abs(qvel).max() > 0.3 * sys.start_speed  # spread over the range
    assert torch.isfinite(states).all() and actions.shape == (6, 20, 2)
