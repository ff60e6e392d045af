"""Every bad system input is one ValueError naming its key, raised before any work.

Through ``build`` (what the command line prints after ``glx: error: ``) for the
config keys, and through the constructors for what needs a model file.
"""

from __future__ import annotations

import pytest
from conftest import compose_cfg
from test_mujoco import write_pendulum

from glx.build import build
from glx.errors import UsageError
from glx.systems import DmcSystem, JointStateSystem, MjcfSystem
from glx.systems.physics import unsupported_reason

# (overrides, the message the command line prints after "glx: error: system (...): ")
CARTPOLE = [
    (["system.x0=[0,0,nan,0]"], "system.x0 must hold finite numbers, got [0.0, 0.0, nan, 0.0]"),
    (["system.box_high=[20,10,3.14,inf]"],
     "system.box_high must hold finite numbers, got [20.0, 10.0, 3.14, inf]"),
    (["system.box_low=[-20,-10,-3.14,.inf]"],
     "system.box_low must be a list of numbers, got [-20, -10, -3.14, '.inf']"),
    (["system.u_max=inf"], "system.u_max must be a finite number, got inf"),
    (["system.m1=nan"], "system.m1 must be a finite number > 0, got nan"),
    (["system.dt=inf"], "system.dt must be a finite number > 0, got inf"),
    (["system.grid_bins=[10,0,10]"], "system.grid_bins must be an integer >= 1, got 0"),
]
REACHER2 = [
    (["system=reacher2", "system.speed_limit=nan"],
     "system.speed_limit must be a finite number > 0, got nan"),
    (["system=reacher2", "system.joint_speed_cap=inf"],
     "system.joint_speed_cap must be a finite number > 0, got inf"),
    (["system=reacher2", "system.start_speed=nan"],
     "system.start_speed must be a finite number > 0, got nan"),
]
MJCF = [  # on the test pendulum (one unlimited hinge), or glx's reacher2 arm
    (["system.x0_qpos=[nan]"], "system.x0_qpos must hold finite numbers, got [nan]"),
    (["system.velocity_limit=nan"], "system.velocity_limit must be a finite number > 0, got nan"),
    (["system.velocity_limit={hinge:inf}"],
     "system.velocity_limit.hinge must be a finite number > 0, got inf"),
    (["system.slide_limit=inf"], "system.slide_limit must be a finite number > 0, got inf"),
    (["system.box_low=[-3,-1]", "system.box_high=[3,inf]"],
     "system.box_high must hold finite numbers, got [3.0, inf]"),
    (["system.box_low=[-3,-1]"], "system.box_low and system.box_high go together"),
    (["system.frame_skip=0"], "system.frame_skip must be an integer >= 1, got 0"),
    (["system.xml_path=reacher2", "system.x0_qpos=[0,3.5]"],
     "system.x0_qpos[1]=3.5 rad is outside the range [-3, 3] rad of joint 'joint1'"),
]
DMC = [
    (["system.velocity_limit=nan"], "system.velocity_limit must be a finite number > 0, got nan"),
    (["system.box_low=[-1,-1,-1,-1]", "system.box_high=[1,1,nan,1]"],
     "system.box_high must hold finite numbers, got [1.0, 1.0, nan, 1.0]"),
]


def _refusal(overrides: list[str]) -> str:
    with pytest.raises(UsageError) as err:
        build(compose_cfg(overrides))
    return str(err.value)


@pytest.mark.parametrize("overrides, message", CARTPOLE + REACHER2)
def test_bad_values_are_one_line_naming_the_key(overrides, message):
    text = _refusal(overrides)
    assert text.startswith("system (glx.systems.") and message in text and "\n" not in text


@pytest.mark.parametrize("overrides, message", MJCF)
def test_bad_mjcf_values_are_one_line_naming_the_key(overrides, message, tmp_path):
    xml = f"system.xml_path={write_pendulum(tmp_path)}"
    text = _refusal(["system=mjcf", xml, *overrides])
    assert text.startswith("system (glx.systems.MjcfSystem): ") and message in text
    assert "\n" not in text


@pytest.mark.parametrize("overrides, message", DMC)
def test_bad_dmc_values_are_one_line_naming_the_key(overrides, message):
    text = _refusal(["system=dmc", "system.task=cartpole/swingup", *overrides])
    assert text.startswith("system (glx.systems.DmcSystem): ") and message in text
    assert "\n" not in text


def test_an_x0_qpos_at_the_end_of_a_range_is_accepted():
    system = MjcfSystem(xml_path="reacher2", x0_qpos=[0.0, 3.0], velocity_limit=10.0)
    assert float(system.to_box(system.x0)[1]) == pytest.approx(3.0)


def test_an_xml_file_mujoco_cannot_parse_is_one_line_naming_it(tmp_path):
    bad = tmp_path / "bad.xml"
    bad.write_text('<mujoco>\n<worldbody>\n<body><joint type="hinge" foo="1"/>'
                   '<geom size=".1"/></body>\n</worldbody></mujoco>\n')
    with pytest.raises(ValueError) as err:
        MjcfSystem(xml_path=str(bad))
    text = str(err.value)
    assert text.startswith(f"MuJoCo cannot load {bad}: ") and "\n" not in text
    assert "unrecognized attribute: 'foo'" in text and "line 3" in text


def test_free_and_ball_joints_are_named_by_their_body(tmp_path):
    xml = tmp_path / "free.xml"
    xml.write_text('<mujoco><worldbody><body name="torso"><freejoint/><geom size=".1"/>'
                   '<body><joint type="ball"/><geom size=".1"/></body></body>'
                   '<body name="arm"><joint name="elbow" type="hinge"/><geom size=".1"/></body>'
                   '</worldbody><actuator><motor joint="elbow" ctrlrange="-1 1"/></actuator>'
                   '</mujoco>')
    with pytest.raises(ValueError) as err:
        MjcfSystem(xml_path=str(xml))
    assert str(err.value) == (f"{xml}: glx needs hinge and slide joints only; body 'torso' "
                              "has a free joint, body #2 (unnamed) has a ball joint")
    with pytest.raises(ValueError, match="body 'torso' has a free joint 'root'"):
        DmcSystem(task="humanoid/stand")


def test_mjcf_and_dmc_systems_are_siblings_that_check_their_model_once(monkeypatch):
    import glx.systems.physics as physics
    assert not issubclass(DmcSystem, MjcfSystem) and not issubclass(MjcfSystem, DmcSystem)
    assert issubclass(DmcSystem, JointStateSystem) and issubclass(MjcfSystem, JointStateSystem)
    calls = {"unsupported_reason": 0, "resolve_xml": 0}

    def counted(name, real):
        def wrapper(*args):
            calls[name] += 1
            return real(*args)
        return wrapper

    monkeypatch.setattr(physics, "unsupported_reason",
                        counted("unsupported_reason", unsupported_reason))
    monkeypatch.setattr(physics, "resolve_xml", counted("resolve_xml", physics.resolve_xml))
    MjcfSystem(xml_path="reacher3", velocity_limit=10.0)
    assert calls == {"unsupported_reason": 1, "resolve_xml": 1}
    DmcSystem(task="pendulum/swingup", velocity_limit=10.0)
    assert calls == {"unsupported_reason": 2, "resolve_xml": 1}
