import dataclasses

import pytest
import yaml

from psag.config import ConfigError
from psag.robot.config import RobotConfig, load_robot_config, mpm_substeps


def _params(tmp_path, robot):
    p = tmp_path / "params.yaml"
    p.write_text(yaml.safe_dump({"robot": robot, "profiles": {"ci": {"robot": {"force_limit": 12.0}}}}))
    return p


def test_section_loads_with_profile_and_types(tmp_path):
    cfg = load_robot_config(_params(tmp_path, {"k2": [0, 0, 1e-3], "kp": 400}), profile="ci")
    assert cfg.k2 == (0.0, 0.0, 1e-3) and cfg.kp == 400.0 and cfg.force_limit == 12.0


def test_bad_keys_are_named(tmp_path):
    with pytest.raises(ConfigError, match="robot.k3"):
        load_robot_config(_params(tmp_path, {"k3": 1.0}))
    with pytest.raises(ConfigError, match="robot.k2"):
        load_robot_config(_params(tmp_path, {"k2": [0, 1]}))
    with pytest.raises(ConfigError, match="control_dt"):
        load_robot_config(_params(tmp_path, {"control_dt": 0.0015}))


def test_repository_params_hold_a_valid_robot_section():
    cfg = load_robot_config("params.yaml")
    assert isinstance(cfg, RobotConfig)


@pytest.mark.parametrize("exchange,dt_max,expected", [(2e-3, 5e-4, 4), (2e-3, 6e-4, 4), (2e-3, 2e-3, 1),
                                                       (1e-3, 3e-4, 4), (2e-3, 1e-2, 1)])
def test_substeps_follow_from_both_time_steps(exchange, dt_max, expected):
    n = mpm_substeps(exchange, dt_max)
    assert n == expected
    assert exchange / n <= dt_max * (1 + 1e-9) and (n == 1 or exchange / (n - 1) > dt_max)
    assert dataclasses.replace(RobotConfig(), control_dt=exchange, plant_dt=exchange / (1 if exchange < 2e-3 else 2),
                               mpm_dt_max=dt_max).mpm_substeps == expected
