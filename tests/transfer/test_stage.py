"""The transfer stage through the port: its items, their inputs, the fail-fast check."""
import pathlib

import pytest

from psag import stages
from psag.stage import StageError, Workspace
from psag.transfer.config import TEST_SCENES, TransferConfig

ROOT = pathlib.Path(__file__).resolve().parents[2]


def test_items_are_the_test_scenes_with_their_task_psag(tmp_path):
    stage = stages.get("transfer")
    ws = Workspace(tmp_path, ROOT / "params.yaml", "default")
    items = stage.items(TransferConfig(), ws)
    assert [i.id for i in items] == list(TEST_SCENES)
    it = {i.id: i for i in items}["pouring_liquid_viscous"]
    assert it.inputs["psag"] == tmp_path / "data" / "graph" / "pouring_liquid"
    assert it.inputs["scene"].name == "pouring_liquid_viscous.yaml" and it.inputs["scene"].is_file()
    assert it.out_dir == tmp_path / "data" / "transfer" / "pouring_liquid_viscous"
    assert it.params["scene"] == "pouring_liquid_viscous" and "scenes" not in it.params


def test_check_names_the_missing_inputs(tmp_path):
    stage = stages.get("transfer")
    ws = Workspace(tmp_path, ROOT / "params.yaml", "default")
    with pytest.raises(StageError, match="shape library"):
        stage.check(TransferConfig(), ws)
    (tmp_path / "data" / "shapes" / "default").mkdir(parents=True)
    (tmp_path / "data" / "shapes" / "default" / "library.npz").write_bytes(b"")
    with pytest.raises(StageError, match="graph PSAGs"):
        stage.check(TransferConfig(), ws)


def test_config_refuses_unknown_scenes_and_sources():
    with pytest.raises(ValueError, match="unknown test scene"):
        TransferConfig(scenes=("cutting_avocado_huge",))
    with pytest.raises(ValueError, match="psag_source"):
        TransferConfig(psag_source="video")
