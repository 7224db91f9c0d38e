"""Can the execute world flatten the dough? A scripted roll of the robot's rolling pin over the dough
of a test scene, its underside held at 55 % of the dough's height above the board, three strokes
across the dough's width, in the trial's own MPM world.

The expectation is the physics': a free rolling pin pressed into a dough and rolled over all of it
leaves the dough lower by about what it was pressed (here well past the paper's 30 %), in one
piece, where it lay. The pin is welded to the flange and its collider cannot turn; held against its
turning and with its friction it drags the dough along the board instead (the co-simulation
meets the material with a free roller: psag.robot.cosim.MpmCoupling.rollers, tools the transfer
mounts with a spin axis)."""
import dataclasses
import pathlib
import sys

import numpy as np
import pytest

sys.path.insert(0, str(pathlib.Path(__file__).parent))
from helpers import methods_registry  # noqa: E402

pytest.importorskip("pydrake")
ROOT = pathlib.Path(__file__).resolve().parents[2]
SCENE = "rolling_dough_large"


class Ctx:
    params: dict = {}


def _roll(tmp_path, free: bool = True, res: int | None = None):
    from psag.corpus.scene import load_spec
    from psag.evaluate.checks import judge
    from psag.evaluate.config import SuccessBounds
    from psag.execute.config import ExecuteConfig
    from psag.execute.runner import run_method
    from psag.execute.trials import trials_of, varied_spec
    from psag.stage import load_config
    from psag.transfer.config import TransferConfig
    from psag.transfer.run import build_program

    m = methods_registry()
    ci = load_config("execute", ExecuteConfig, ROOT / "params.yaml", "ci")
    sim = ci.sim if res is None else dataclasses.replace(ci.sim, res_by_task={}, res=res)
    cfg = dataclasses.replace(ci, scenes=(SCENE,), trials_per_scene=1, sim=sim, meshcat=False)
    trial = trials_of(cfg)[0]
    spec = varied_spec(load_spec(f"test/{SCENE}"), trial.variation)
    tr = TransferConfig()
    if not free:       # the pin mounted without its spin axis: held against turning
        tr = dataclasses.replace(tr, tools={k: dataclasses.replace(v, spin_axis=None) for k, v in tr.tools.items()})
    dough, board = spec.object("dough"), spec.object("board")
    h = float(dough.size["height"])
    c = np.add(tr.cell.scene_origin, dough.pos)
    top = board.pos[2]                                      # the board's top (cell z = table z here)
    r = 0.025                                               # the robot pin's radius (psag/robot/scenarios/roll_dough.yaml)
    axis_z = top + 0.55 * h + r
    span = float(dough.size["radius"])
    xs = [c[0] - span, c[0] - span, c[0] + span, c[0] - span, c[0] + span]
    zs = [axis_z + 0.04] + [axis_z] * 4
    times = np.r_[0.0, 0.4, 0.9, 1.4, 1.9]
    X = np.tile(np.eye(4), (5, 1, 1))
    X[:, :3, 3] = np.c_[xs, np.full(5, c[1]), zs]
    program, facts = build_program(tr, trial.task, X, times, np.zeros((5, 3)), False, "rolling_pin")
    S = len(program.arms[facts["arm"]].t)
    on = program.arms[facts["arm"]].t >= 0.4                # the plan's contact steps: from the press on
    m.METHODS["test_roll"] = lambda ctx: m.MethodProgram(program, "position", None, on, {})
    out = tmp_path / trial.id / "test_roll"
    status, run = run_method("test_roll", m.METHODS["test_roll"], Ctx(), trial, spec, cfg, tr, out)
    assert status["status"] == "completed", status
    z = np.load(out / "final_state.npz")
    return run, judge(trial.task, out, SuccessBounds()), z["x0"], z["x"]


def test_a_free_pin_rolled_over_the_dough_flattens_it_in_the_ci_execute_world(tmp_path):
    run, verdict, x0, x = _roll(tmp_path)
    assert run["grid_res"] >= 32
    n = verdict.numbers
    assert n["reduction"] >= 0.3 and n["pieces"] == 1, verdict.to_json()
    assert abs(np.median(x[:, 0]) - np.median(x0[:, 0])) < 0.02       # rolled over where it lay, not shoved


@pytest.mark.slow
def test_a_pin_held_against_turning_drags_the_dough_instead(tmp_path):
    run, verdict, x0, x = _roll(tmp_path, free=False)
    assert verdict.numbers["reduction"] < 0.3
    assert np.median(x[:, 0]) - np.median(x0[:, 0]) > 0.03


@pytest.mark.slow
def test_at_16_cells_the_dough_is_two_cells_tall_and_the_roll_does_not_flatten_it(tmp_path):
    run, verdict, _, _ = _roll(tmp_path, res=16)
    assert run["grid_res"] == 16 and verdict.numbers["reduction"] < 0.3


def test_a_roller_meets_the_material_without_friction_or_stuck_nodes():
    from psag.robot.cosim import MpmCoupling
    from psag.robot.scenario import load_scenario
    import psag.sim as sim

    sc = load_scenario("roll_dough")
    body = sim.ParticleBody("d", sim.material("dough"), np.zeros((1, 3), np.float32) + [0.5, 0, 0.03])
    pose = {"rolling_pin": ((0.5, 0.0, 0.1), (1.0, 0.0, 0.0, 0.0))}
    held = MpmCoupling([body], (0.4, -0.1, 0.0), (0.6, 0.1, 0.2), 16, tools=["rolling_pin"]).colliders(sc, pose)[0]
    free = MpmCoupling([body], (0.4, -0.1, 0.0), (0.6, 0.1, 0.2), 16, tools=["rolling_pin"],
                       rollers=["rolling_pin"]).colliders(sc, pose)[0]
    assert (held.friction, held.stick) == (sc.tool("rolling_pin").friction, True)
    assert (free.friction, free.stick) == (0.0, False)
