"""The README says only what is true: every stage its table names exists in dvc.yaml and the
registry, and every registered stage is in the table."""
import pathlib
import re

import yaml

from psag import stages

ROOT = pathlib.Path(__file__).resolve().parents[1]


def _table_stages() -> list[str]:
    text = (ROOT / "README.md").read_text()
    section = text[text.index("## Stages and the command line"):]
    section = section[:section.index("\n## ", 5)]
    return re.findall(r"^\| `([a-z_]+)` \|", section, flags=re.M)


def test_the_readme_stage_table_matches_dvc_and_the_registry():
    named = _table_stages()
    dvc = set(yaml.safe_load((ROOT / "dvc.yaml").read_text())["stages"])
    assert named, "the README has no stage table"
    assert set(named) <= dvc, f"README names stages dvc.yaml lacks: {sorted(set(named) - dvc)}"
    assert set(named) == set(stages.available()), (named, stages.available())
    assert set(stages.PLANNED).isdisjoint(named)
