import copy

import numpy as np
import pytest
import yaml

from psag.robot.config import RobotConfig
from psag.robot.ik import DiffIK, pose_error, to_rigid_transform
from psag.robot.scenario import SCENARIO_DIR, list_scenarios, load_scenario, parse_scenario

TASKS = {"cut_avocado", "cut_vegetable", "pour_liquid", "roll_dough", "slice_pizza"}


def test_every_task_has_a_scenario_and_avocado_uses_both_arms():
    assert set(list_scenarios()) == TASKS
    sc = load_scenario("cut_avocado")
    assert {a.holds for a in sc.arms} == {"avocado_holder", "knife"}


@pytest.mark.parametrize("name", sorted(TASKS))
def test_start_configuration_puts_the_tool_at_its_start_pose(name):
    sc = load_scenario(name)
    for a in sc.arms:
        if a.start is None:
            continue
        X = DiffIK(sc, a.name, RobotConfig()).tool_pose(np.array(a.q0))
        dp, da = pose_error(X, to_rigid_transform(a.start))
        assert dp < 1e-3 and da < 1.0, (name, a.name, dp, da)


def _raw(name):
    with open(f"{SCENARIO_DIR}/{name}.yaml") as f:
        return yaml.safe_load(f)


def test_bad_scenarios_are_refused_with_the_key_named():
    d = _raw("cut_avocado")
    bad = copy.deepcopy(d); bad["arms"]["left"]["holds"] = "spoon"
    with pytest.raises(ValueError, match="arms.left.holds: unknown tool 'spoon'"):
        parse_scenario(bad)
    bad = copy.deepcopy(d); bad["arms"]["left"]["holds"] = "knife"
    with pytest.raises(ValueError, match="held by two arms"):
        parse_scenario(bad)
    bad = copy.deepcopy(d); bad["tools"]["knife"]["mount"] = {"quat": [1, 1, 0, 0]}
    with pytest.raises(ValueError, match="tools.knife.mount.quat: must be a unit quaternion"):
        parse_scenario(bad)
    bad = copy.deepcopy(d); bad["arms"]["right"]["q0"] = [0, 0, 0, 0.5, 0, 1, 0]
    with pytest.raises(ValueError, match="arms.right.q0: outside the joint limits at \\['panda_joint4'\\]"):
        parse_scenario(bad)
    bad = copy.deepcopy(d); bad["tools"]["knife"]["shapes"][0] = {"type": "cone", "radius": 0.1}
    with pytest.raises(ValueError, match="shape type must be one of"):
        parse_scenario(bad)
    bad = copy.deepcopy(d); bad["tools"]["knife"]["shapes"][0]["radius"] = 0.01
    with pytest.raises(ValueError, match=r"tools.knife.shapes\[0\].radius: unknown key"):
        parse_scenario(bad)
    bad = copy.deepcopy(d); del bad["arms"]["left"]["holds"]
    with pytest.raises(ValueError, match="arms.left.holds: missing required key"):
        parse_scenario(bad)
    bad = copy.deepcopy(d); bad["tools"]["knife"]["mass"] = "heavy"
    with pytest.raises(ValueError, match="tools.knife.mass: expected float"):
        parse_scenario(bad)


def test_mpm_world_needs_objects_and_known_fixtures():
    from psag.robot.cosim import MpmCoupling, scenario_coupling
    d = _raw("roll_dough")
    d.pop("objects")
    with pytest.raises(ValueError, match="roll_dough: no deformable objects"):
        scenario_coupling(parse_scenario(d))
    sc = load_scenario("roll_dough")
    c = MpmCoupling([], (0, 0, 0), (1, 1, 1), 16, tools=["rolling_pin"], fixtures=["oven"])
    with pytest.raises(KeyError, match="no fixture 'oven' in scenario roll_dough"):
        c.colliders(sc, {"rolling_pin": ((0.5, 0, 0.1), (0, 1, 0, 0))})


def _pose_matches(pose, raw):
    """A parsed Pose against its YAML form: pos, and the rotation of quat or rpy_deg (scipy)."""
    from scipy.spatial.transform import Rotation

    raw = raw or {}
    np.testing.assert_allclose(pose.pos, raw.get("pos", [0, 0, 0]), atol=0)
    if "rpy_deg" in raw:
        x, y, z, w = Rotation.from_euler("xyz", raw["rpy_deg"], degrees=True).as_quat()
        expected = [w, x, y, z]
    else:
        expected = raw.get("quat", [1, 0, 0, 0])
    np.testing.assert_allclose(pose.quat, expected, atol=1e-12)


def _shapes_match(shapes, raw):
    assert len(shapes) == len(raw)
    for s, r in zip(shapes, raw):
        assert s.kind == r["type"]
        assert {k: list(v) if isinstance(v, tuple) else v for k, v in s.dims} == {
            k: v for k, v in r.items() if k not in ("type", "pos", "quat", "rpy_deg")}
        _pose_matches(s.pose, r)


@pytest.mark.parametrize("name", sorted(TASKS))
def test_every_scenario_field_holds_the_yaml_value_or_the_default(name):
    from psag.robot import panda

    raw, sc = _raw(name), load_scenario(name)
    assert (sc.name, sc.task, sc.description) == (raw["name"], raw["task"], raw.get("description", ""))
    assert [a.name for a in sc.arms] == list(raw["arms"])
    for a in sc.arms:
        r = raw["arms"][a.name]
        assert a.holds == r["holds"]
        np.testing.assert_array_equal(a.q0, r.get("q0", panda.HOME_Q))
        _pose_matches(a.base, r.get("base"))
        assert (a.start is None) == ("start" not in r)
        if a.start is not None:
            _pose_matches(a.start, r["start"])
    assert [t.name for t in sc.tools] == list(raw["tools"])
    for t in sc.tools:
        r = raw["tools"][t.name]
        assert (t.mass, t.friction) == (r["mass"], r.get("friction", 0.5))
        _pose_matches(t.X_sensor_tool, r.get("mount"))
        _shapes_match(t.shapes, r["shapes"])
    assert [f.name for f in sc.fixtures] == list(raw.get("fixtures") or {})
    for f in sc.fixtures:
        r = raw["fixtures"][f.name]
        assert f.friction == r.get("friction", 0.5)
        _pose_matches(f.pose, r.get("pose"))
        _shapes_match(f.shapes, r["shapes"])
        assert (f.cavity is None) == ("cavity" not in r)
        if f.cavity is not None:
            _shapes_match((f.cavity,), [r["cavity"]])
    assert [o.name for o in sc.objects] == list(raw.get("objects") or {})
    for o in sc.objects:
        r = raw["objects"][o.name]
        assert o.material == r["material"]
        _pose_matches(o.pose, r.get("pose"))
        _shapes_match(o.shapes, r["shapes"])
