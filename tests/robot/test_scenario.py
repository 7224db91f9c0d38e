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
    with pytest.raises(ValueError, match="tools.knife.mount.quat must be a unit quaternion"):
        parse_scenario(bad)
    bad = copy.deepcopy(d); bad["arms"]["right"]["q0"] = [0, 0, 0, 0.5, 0, 1, 0]
    with pytest.raises(ValueError, match="q0 outside the joint limits at \\['panda_joint4'\\]"):
        parse_scenario(bad)
    bad = copy.deepcopy(d); bad["tools"]["knife"]["shapes"][0] = {"type": "cone", "radius": 0.1}
    with pytest.raises(ValueError, match="shape type must be one of"):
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
