"""The evaluate stage on a tmp workspace holding two hand-built execute trials of the profile (and a
stale one it does not define): verdicts per trial, Table I in the metrics and the reports, a bad
outcome recorded as such without stopping the trial, a trial the profile defines but nobody ran as
missing."""
import json
import pathlib

import numpy as np
import pytest
import yaml

from psag.evaluate.config import EvaluateConfig
from psag.evaluate.stage import judge_trial, write_tables
from tests.evaluate.outcomes import H, lattice, observables, split, write
from tests.evaluate.test_checks import CARTON, CUP

ROOT = pathlib.Path(__file__).resolve().parents[2]


def _trial(root: pathlib.Path, scene: str, task: str, seed: int) -> pathlib.Path:
    d = root / "data" / "execute" / f"{scene}-s{seed}"
    (d / "perception").mkdir(parents=True)               # the trial's perception: not a method
    (d / "trial.json").write_text(json.dumps(             # as psag.execute.trials.trial_json writes it
        {"trial": d.name, "scene": scene, "task": task, "seed": seed,
         "variation": {"shift_m": [0.01, 0.0], "yaw_deg": 5.0, "material": {"E": 1.1, "yield_stress": 0.9},
                       "camera_seed": 3}, "spec_digest": "0" * 16, "moved": ["dough"]}))
    return d


DOUGH, POUR = "rolling_dough_large-s600", "pouring_liquid_tall_cup-s400"   # the ci profile's trials of the two scenes


def _params(tmp_path: pathlib.Path, scenes: list[str]) -> pathlib.Path:
    """params.yaml with the ci profile's execute scenes cut to `scenes` (one trial each, psag and yodo)."""
    params = yaml.safe_load((ROOT / "params.yaml").read_text())
    params["profiles"]["ci"]["execute"]["scenes"] = scenes
    path = tmp_path / "params.yaml"
    path.write_text(yaml.safe_dump(params, sort_keys=False))
    return path


def _workspace(root: pathlib.Path) -> None:
    dough = _trial(root, "rolling_dough_large", "rolling_dough", 600)
    x0 = lattice(12, 12, 6)
    c = x0.mean(0)
    flat = x0.copy()
    flat[:, :2] = c[:2] + (x0[:, :2] - c[:2]) * np.sqrt(2)
    flat[:, 2] = x0[:, 2].min() + (x0[:, 2] - x0[:, 2].min()) / 2
    write(dough / "psag", "rolling_dough", x0, flat)                                         # success
    write(dough / "yodo", "rolling_dough", x0, split(flat, flat[:, 0] < c[0], 6 * H), method="yodo")  # separated
    pour = _trial(root, "pouring_liquid_tall_cup", "pouring_liquid", 400)
    x = lattice(10, 10, 10, lo=(-0.025, -0.025, 0.006))
    write(pour / "psag", "pouring_liquid", x + [0.2, 0, 0.15], x, observables(), [CUP, CARTON])   # success
    write(pour / "yodo", "pouring_liquid", None, None, status="force_limit", method="yodo")
    # left by a larger profile's run: a second dough trial, and a method the ci profile does not run
    stale = _trial(root, "rolling_dough_large", "rolling_dough", 601)
    write(stale / "psag", "rolling_dough", x0, flat)
    write(stale / "yodo", "rolling_dough", x0, flat, method="yodo")
    write(dough / "tf", "rolling_dough", x0, flat, method="tf")


@pytest.mark.usefixtures("prefect_server")
def test_the_stage_judges_every_trial_and_writes_table_one(tmp_path):
    from flows.stage_flow import stage_flow
    from psag import stages

    root = tmp_path / "work"
    _workspace(root)
    params = _params(tmp_path, ["pouring_liquid_tall_cup", "rolling_dough_large", "slicing_pizza_flatbread"])
    stage_flow(stages.get("evaluate"))(profile="ci", params_path=str(params), root=str(root))

    assert sorted(p.name for p in (root / "data/evaluate").iterdir()) == sorted(
        [DOUGH, POUR, "slicing_pizza_flatbread-s800"])              # not the stale s601
    v = json.loads((root / f"data/evaluate/{DOUGH}/verdicts.json").read_text())
    assert set(v["methods"]) == {"psag", "yodo"} and v["task"] == "rolling_dough"
    assert v["methods"]["psag"]["success"] and v["methods"]["yodo"]["cause"] == "pieces"
    m = json.loads((root / "reports/metrics/evaluate.json").read_text())
    pizza = json.loads((root / "data/evaluate/slicing_pizza_flatbread-s800/verdicts.json").read_text())
    assert {m: x["cause"] for m, x in pizza["methods"].items()} == {"psag": "missing", "yodo": "missing"}
    assert "slicing_pizza_flatbread-s800: no trial.json" in pizza["methods"]["psag"]["detail"]
    rates = m["table"]["rates"]
    assert (rates["psag"]["all"]["k"], rates["psag"]["all"]["n"]) == (2, 3)      # the stale trial's success not counted
    assert (rates["yodo"]["all"]["k"], rates["yodo"]["all"]["n"]) == (0, 3)
    assert "tf" not in rates                                                     # nor the method ci does not run
    assert m["failures"]["yodo"]["all"] == {"force_limit": 1, "missing": 1, "pieces": 1}
    assert m["goals"]["pouring_liquid"]["psag_above_every_baseline"] is True
    assert m["bounds"]["rolling_dough"]["min_reduction"] == 0.3
    md = (root / "reports/evaluate/table1.md").read_text()
    assert "| YODO | 0 % [0, 79] (0/1) | 0 % [0, 79] (0/1) | 0 % [0, 79] (0/1) | 0 % [0, 56] (0/3) |" in md
    assert "The paper's Table I" in md
    csv = (root / "reports/evaluate/success.csv").read_text().splitlines()
    assert csv[0] == "label,task,method,success_rate,ci_low,ci_high,successes,n,paper_rate" and len(csv) == 7
    assert "pouring_liquid / psag,pouring_liquid,psag,1.0,0.2065,1.0,1,1,0.8" in csv
    for png in ("success.png", "failures.png"):
        assert (root / "reports/evaluate" / png).read_bytes()[:4] == b"\x89PNG"


def test_a_malformed_outcome_fails_that_method_only(tmp_path):
    _workspace(tmp_path)
    trial = tmp_path / f"data/execute/{DOUGH}"
    (trial / "yodo" / "final_state.npz").write_bytes(b"not an npz")
    v = judge_trial(EvaluateConfig(), trial)
    assert v["methods"]["psag"]["success"]
    bad = v["methods"]["yodo"]
    assert bad["cause"] == "invalid_outcome" and "final_state.npz: not a readable npz file" in bad["detail"]


def test_the_tables_are_byte_identical_for_the_same_verdicts(tmp_path):
    _workspace(tmp_path)
    cfg = EvaluateConfig()
    verdicts = [judge_trial(cfg, tmp_path / "data/execute" / t) for t in (POUR, DOUGH)]
    a, b = write_tables(cfg, verdicts, tmp_path / "a"), write_tables(cfg, verdicts, tmp_path / "b")
    assert a == b
    for f in ("table1.md", "success.csv", "success.png", "failures.png"):
        assert (tmp_path / "a" / f).read_bytes() == (tmp_path / "b" / f).read_bytes(), f


def test_the_items_are_the_profiles_trials_not_the_folders_on_disk(tmp_path):
    from psag.evaluate.stage import items
    from psag.execute.config import ExecuteConfig
    from psag.execute.trials import trials_of
    from psag.stage import Workspace

    _workspace(tmp_path)
    ws = Workspace(tmp_path, _params(tmp_path, ["rolling_dough_large", "pouring_liquid_tall_cup"]), "ci")
    got = items(EvaluateConfig(), ws)
    assert [i.id for i in got] == [t.id for t in trials_of(ws.config("execute", ExecuteConfig))] == [DOUGH, POUR]
    dough = got[0]
    assert dough.params["methods"] == ["psag", "yodo"] and dough.params["trial"]["task"] == "rolling_dough"
    assert not any(k.startswith("tf/") for k in dough.inputs)           # the stale method's files are no input


def test_without_execute_trials_the_stage_says_what_to_run(tmp_path):
    from psag.evaluate.stage import items
    from psag.stage import StageError, Workspace

    stale = _trial(tmp_path, "rolling_dough_large", "rolling_dough", 601)   # not one of the ci profile's
    write(stale / "psag", "rolling_dough", lattice(4, 4, 4), lattice(4, 4, 4))
    with pytest.raises(StageError, match=r"no trials in .*data/execute of the 5 this profile defines .*run the execute"):
        items(EvaluateConfig(), Workspace(tmp_path, ROOT / "params.yaml", "ci"))
