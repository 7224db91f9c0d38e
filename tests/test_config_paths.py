"""Configured output paths stay inside the repository's data/ unless absolute on purpose; the error names the key."""
import dataclasses

import pytest
import yaml

from psag.config import ConfigError, check_output_paths, load_config, output_path
from psag.shapes.config import ShapesConfig


def params(tmp_path, shapes_dir):
    path = tmp_path / "params.yaml"
    path.write_text(yaml.safe_dump({"shapes": {"dir": shapes_dir}}))
    return path


@pytest.mark.parametrize("value", ["../x", "data/../../x", "data/../reports/x", "reports/shapes", "data", "./x"])
def test_relative_path_leaving_data_is_refused_naming_the_key(tmp_path, value):
    with pytest.raises(ConfigError, match=r"shapes\.dir: output path .* outside the repository's data/") as err:
        load_config("shapes", ShapesConfig, params(tmp_path, value))
    assert str(tmp_path / "params.yaml") in str(err.value)


@pytest.mark.parametrize("value", ["data/shapes/ci", "data/x/../shapes/mine", str("/srv/psag/shapes")])
def test_paths_below_data_or_absolute_are_kept(tmp_path, value):
    assert load_config("shapes", ShapesConfig, params(tmp_path, value)).dir == value


def test_nested_output_paths_are_checked_too():
    @dataclasses.dataclass(frozen=True)
    class Out:
        report_dir: str = output_path("data/reports")

    @dataclasses.dataclass(frozen=True)
    class Stage:
        out: Out = Out()

    check_output_paths(Stage(), "stage")
    with pytest.raises(ConfigError, match=r"^stage\.out\.report_dir: "):
        check_output_paths(Stage(Out("../../etc")), "stage")
