"""The execute stage is registered, lists one item per trial with its inputs, and summarises statuses."""
import json
import pathlib

from psag import stages
from psag.execute.metrics import summarize_trials
from psag.stage import Workspace

ROOT = pathlib.Path(__file__).resolve().parents[2]


def test_registered_and_items_are_the_ci_trials(tmp_path):
    st = stages.get("execute")
    assert "execute" not in stages.PLANNED
    (tmp_path / "data" / "ground" / "cutting_vegetable").mkdir(parents=True)   # grounded: only this video
    ws = Workspace(tmp_path, ROOT / "params.yaml", "ci")
    cfg = ws.config("execute", st.config)
    items = st.items(cfg, ws)
    assert [i.id for i in items] == ["cutting_avocado_firm-s0", "cutting_vegetable_banana-s200",
                                     "pouring_liquid_tall_cup-s400", "rolling_dough_large-s600",
                                     "slicing_pizza_flatbread-s800"]
    it = items[1]
    assert it.out_dir == tmp_path / "data" / "execute" / it.id and it.reports == tmp_path / "reports" / "execute"
    assert it.inputs["demo_psag"] == tmp_path / "data" / "ground" / "cutting_vegetable"
    assert "demo_psag" not in items[0].inputs    # not grounded: its PSAG methods fail, its baselines still run
    assert it.inputs["demo_graph"] == tmp_path / "data" / "graph" / "cutting_vegetable"
    assert it.inputs["scene"].name == "cutting_vegetable_banana.yaml"
    assert it.params["execute"]["methods"] == ["psag", "yodo"] and it.params["trial"]["seed"] == 200
    json.dumps(it.params)                                     # the cache key's slice is JSON


def test_trial_params_round_trip():
    from psag.execute.config import ExecuteConfig
    from psag.execute.stage import trial_of
    from psag.execute.trials import trials_of
    import dataclasses

    t = trials_of(ExecuteConfig(scenes=("rolling_dough_stiff",)))[1]
    assert trial_of(json.loads(json.dumps(dataclasses.asdict(t)))) == t


def test_summary_counts_statuses_per_method_and_task():
    s = lambda m, t, st, c="": {"method": m, "trial": t, "status": st, "cause": c}
    per = {"a-s0": {"psag": s("psag", "a-s0", "completed"), "yodo": s("yodo", "a-s0", "force_limit", "force_limit: x")},
           "b-s0": {"psag": s("psag", "b-s0", "diverged", "diverged: y"), "yodo": s("yodo", "b-s0", "completed")}}
    out = summarize_trials(per, {"a-s0": "cutting_avocado", "b-s0": "rolling_dough"})
    assert out["trials"] == 2
    assert out["methods"]["psag"]["statuses"] == {"completed": 1, "diverged": 1}
    assert out["methods"]["psag"]["per_task"]["rolling_dough"] == {"trials": 1, "completed": 0, "statuses": {"diverged": 1}}
    assert out["methods"]["yodo"]["failures"] == {"a-s0": "force_limit: x"}
    assert "seconds_per_trial_mean" not in out["methods"]["psag"]   # timings: reports/bench/timings/execute.json


def test_a_subset_parameter_file_runs_only_its_scenes_methods_and_trials(tmp_path):
    import sys
    import pytest
    sys.path.insert(0, str(ROOT / "scripts"))
    from params_subset import main

    out = tmp_path / "subset.yaml"
    assert main(["--out", str(out), "--scenes", "slicing_pizza_flatbread,cutting_vegetable_tomato",
                 "--methods", "psag,yodo", "--trials", "1"]) == 0
    st = stages.get("execute")
    ws = Workspace(tmp_path, out, "default")
    items = st.items(ws.config("execute", st.config), ws)
    # the same trial ids (seeds) as the full stage's first trial of each scene
    full = Workspace(tmp_path, ROOT / "params.yaml", "default")
    first = {i.id for i in st.items(full.config("execute", st.config), full)}
    assert sorted(i.id for i in items) == ["cutting_vegetable_tomato-s300", "slicing_pizza_flatbread-s800"]
    assert {i.id for i in items} <= first
    assert all(i.params["execute"]["methods"] == ["psag", "yodo"] for i in items)
    with pytest.raises(SystemExit, match="not among execute.scenes"):
        main(["--out", str(out), "--scenes", "no_such_scene"])
