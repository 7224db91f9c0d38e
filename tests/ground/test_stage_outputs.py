"""Every `data/` output that dvc.yaml names for the ground stage exists after a run, also the folder of
a PSAG source the profile does not ground (DVC fails `dvc repro` on a missing output: the default
profile grounds `graph` only, and `dvc repro ground` stopped with "output 'data/ground_gt' does not
exist" after all five videos were grounded)."""
import pathlib

import yaml

from psag import stages
from psag.stage import Workspace

ROOT = pathlib.Path(__file__).resolve().parents[2]


def dvc_data_outputs(stage: str) -> list[str]:
    outs = yaml.safe_load((ROOT / "dvc.yaml").read_text())["stages"][stage]["outs"]
    names = [next(iter(o)) if isinstance(o, dict) else o for o in outs]
    return [n for n in names if n.startswith("data/")]


def test_every_dvc_output_folder_of_ground_exists_after_a_run_of_the_default_sources(tmp_path):
    ws = Workspace(tmp_path, ROOT / "params.yaml", "default")
    stage = stages.get("ground")
    cfg = ws.config("ground", stage.config)
    assert "graph_gt" not in cfg.sources          # the case: a source the profile does not ground
    wanted = dvc_data_outputs("ground")
    assert "data/ground_gt" in wanted
    stage.summarize(cfg, ws, {})                  # what the flow calls once the items ran (none here)
    missing = [o for o in wanted if not (tmp_path / o).is_dir()]
    assert not missing, missing
