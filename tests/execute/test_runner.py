"""The runner on a tiny scene: every contract file is written, a force-limit stop and a method that
makes no program are recorded failures with their causes, never raised."""
import json
import pathlib
import sys

import numpy as np
import pytest

sys.path.insert(0, str(pathlib.Path(__file__).parent))
from helpers import methods_registry, straight_cut  # noqa: E402

from psag.corpus.scene import load_spec  # noqa: E402
from psag.execute.config import ExecuteConfig, WorldSim  # noqa: E402
from psag.execute.trials import trials_of, varied_spec  # noqa: E402
from psag.transfer.config import TransferConfig  # noqa: E402

pytest.importorskip("pydrake")
SCENE = "cutting_vegetable_tomato"
CFG = ExecuteConfig(scenes=(SCENE,), trials_per_scene=1, sim=WorldSim(res=12, particles=400), meshcat=False,
                    force_limit=3.0, settle_s=0.05)


class Ctx:
    params: dict = {}


@pytest.fixture(scope="module")
def trial():
    t = trials_of(CFG)[0]
    return t, varied_spec(load_spec(f"test/{SCENE}"), t.variation)


@pytest.fixture(scope="module")
def pressed(trial, tmp_path_factory):
    """A knife pushed straight down through the tomato under position control, the force limit at 3 N."""
    from psag.execute.runner import run_method

    m = methods_registry()
    t, spec = trial
    tr = TransferConfig()
    c = np.add(tr.cell.scene_origin, spec.object("tomato").pos)
    program, normal, expected = straight_cut(tr, t.task, c, top_z=0.095, bottom_z=0.03, seconds=0.2, hold_s=0.05)
    m.METHODS["test_press"] = lambda ctx: m.MethodProgram(program, "position", None, expected, {"made": "by the test"})
    out = tmp_path_factory.mktemp("execute") / t.id / "test_press"
    status, facts = run_method("test_press", m.METHODS["test_press"], Ctx(), t, spec, CFG, tr, out, out.parent / "reports")
    return out, status, facts, program


def test_every_contract_file_is_written_and_readable(pressed, trial):
    from psag.execute.tables import OBSERVABLES, ROLLOUT

    out, status, facts, program = pressed
    for f in ("status.json", "rollout.parquet", "observables.parquet", "final_state.npz", "world.json", "program"):
        assert (out / f).exists(), f
    assert (out.parent / "reports" / f"{trial[0].id}_test_press.png").is_file()
    s = json.loads((out / "status.json").read_text())
    assert set(s) == {"method", "trial", "status", "cause", "control", "k2", "duration_s"}
    assert s["control"] == "position" and s["k2"] == 0.0
    r = ROLLOUT.read(out / "rollout.parquet").to_pydict()
    assert set(r["arm"]) == {"left", "right"} and set(r["tool"]) == {None, "knife"}
    o = OBSERVABLES.read(out / "observables.parquet").to_pydict()
    dt = TransferConfig().robot.control_dt
    np.testing.assert_allclose(np.diff(o["time"]), dt, atol=1e-9)           # one row per exchange step
    assert any(o["tool_contact"]) and any(o["contact_expected"]) and np.isnan(o["obstacle_min_m"]).all()
    z = np.load(out / "final_state.npz")
    assert z["x0"].shape == z["x"].shape and z["x"].dtype == np.float32 and z["body"].dtype == np.int16
    assert list(z["body_names"]) == ["tomato"] and float(z["spacing"]) > 0 and np.all(z["mass"] > 0)
    assert not np.array_equal(z["x"], z["x0"])                                   # the knife moved the material
    w = json.loads((out / "world.json").read_text())
    assert {c["name"]: c["role"] for c in w["colliders"]} == {"knife": "tool", "board": "support"}
    assert w["obstacle"] is None and w["supports"] == {"board": pytest.approx(0.015)}
    assert w["bodies"][0]["E"] == pytest.approx(float(load_spec(f"test/{SCENE}").object("tomato").material["E"])
                                                 * trial[0].variation.material["E"])


def test_a_force_limit_stop_is_recorded_with_its_cause(pressed):
    from psag.execute.tables import ROLLOUT

    out, status, facts, _ = pressed
    assert status["status"] == "force_limit"
    assert status["cause"].startswith("force_limit: arm right: force limit 3.0 N exceeded at t=")
    r = ROLLOUT.read(out / "rollout.parquet").to_pydict()
    stopped = [s for a, s in zip(r["arm"], r["stopped"]) if a == "right"]
    assert stopped[-1] and not stopped[0]


def test_a_method_without_a_program_is_a_recorded_failure(trial, tmp_path):
    from psag.execute.runner import run_method

    m = methods_registry()

    def refuse(ctx):
        raise m.MethodError("no knife among the fitted objects")

    status, _ = run_method("refuse", refuse, Ctx(), trial[0], trial[1], CFG, TransferConfig(), tmp_path / "refuse")
    assert status["status"] == "no_program" and status["cause"] == "no_program: no knife among the fitted objects"
    assert json.loads((tmp_path / "refuse" / "status.json").read_text()) == status

    def broken(ctx):
        return 1 / 0

    status, _ = run_method("broken", broken, Ctx(), trial[0], trial[1], CFG, TransferConfig(), tmp_path / "broken")
    assert status["status"] == "error" and "ZeroDivisionError" in status["cause"]
