"""Can the execute world cut at all? A scripted straight plunge of the robot's knife through the
banana of a test scene, down past the board's top, in the trial's own MPM world: at the ci
profile's grid for the task it leaves two pieces that pass the paper's check; at 16 cells (what
the ci profile gave every task before) the knife, thickened to two grid cells, is 4.6 cm thick,
wider than the 3.6 cm banana, and the same plunge does not make the cut.

The expectation is the physics', not the code's: a blade pushed through a body to the board
leaves two bodies. How far past the board's top the edge must go is set by the blade's thickened
half-thickness (the material under the edge is pushed out of the nearest surface of the knife and
of the board: only an edge deeper than the blade's half-thickness under the board's top lets it
out sideways), so the plunge ends 11 mm below the top, as the corpus's cutting script does (its
bottom_z 0.004 under a board top at 0.015)."""
import pathlib
import sys

import numpy as np
import pytest

sys.path.insert(0, str(pathlib.Path(__file__).parent))
from helpers import methods_registry  # noqa: E402

pytest.importorskip("pydrake")
ROOT = pathlib.Path(__file__).resolve().parents[2]
SCENE = "cutting_vegetable_banana"


class Ctx:
    params: dict = {}


def _ci_execute():
    from psag.execute.config import ExecuteConfig
    from psag.stage import load_config
    return load_config("execute", ExecuteConfig, ROOT / "params.yaml", "ci")


def _plunge(tmp_path, res: int | None) -> tuple[dict, object]:
    import dataclasses

    from scipy.spatial.transform import Rotation

    from psag.corpus.scene import load_spec
    from psag.evaluate.checks import judge
    from psag.evaluate.config import SuccessBounds
    from psag.execute.runner import run_method
    from psag.execute.trials import trials_of, varied_spec
    from psag.transfer.config import TransferConfig
    from psag.transfer.run import build_program

    m = methods_registry()
    ci = _ci_execute()
    sim = ci.sim if res is None else dataclasses.replace(ci.sim, res_by_task={}, res=res)
    cfg = dataclasses.replace(ci, scenes=(SCENE,), trials_per_scene=1, sim=sim, meshcat=False)
    trial = trials_of(cfg)[0]
    spec = varied_spec(load_spec(f"test/{SCENE}"), trial.variation)
    tr = TransferConfig()
    banana, board = spec.object("banana"), spec.object("board")
    c = np.add(tr.cell.scene_origin, banana.pos)
    top, bottom = banana.pos[2] + 0.03, board.pos[2] - 0.011     # edge: 3 cm over the banana's centre -> under the board's top
    n = 7
    times = np.r_[np.linspace(0.0, 0.6, n - 1), 0.7]
    X = np.tile(np.eye(4), (n, 1, 1))
    X[:, :3, :3] = Rotation.from_euler("z", 90, degrees=True).as_matrix()     # blade across the banana's length (x)
    X[:, :3, 3] = np.c_[np.full(n, c[0]), np.full(n, c[1]), np.r_[np.linspace(top, bottom, n - 1), bottom]]
    program, facts = build_program(tr, trial.task, X, times, np.zeros((n, 3)), False, "knife")
    S = len(program.arms[facts["arm"]].t)
    m.METHODS["test_plunge"] = lambda ctx: m.MethodProgram(program, "position", None, np.ones(S, bool), {})
    out = tmp_path / trial.id / "test_plunge"
    status, run = run_method("test_plunge", m.METHODS["test_plunge"], Ctx(), trial, spec, cfg, tr, out)
    assert status["status"] == "completed", status
    return run, judge(trial.task, out, SuccessBounds())


def test_the_ci_world_of_the_cutting_task_cuts_on_a_grid_finer_than_16():
    sim = _ci_execute().sim
    assert sim.res_by_task.get("cutting_vegetable", sim.res) >= 32


def test_a_plunge_through_the_banana_cuts_it_in_the_ci_execute_world(tmp_path):
    run, verdict = _plunge(tmp_path, None)
    assert run["grid_res"] == 32
    assert verdict.success, verdict.to_json()
    assert verdict.numbers["pieces"] == 2


def test_the_same_plunge_at_16_cells_does_not_cut(tmp_path):
    run, verdict = _plunge(tmp_path, 16)
    assert run["grid_res"] == 16
    assert not verdict.success and verdict.numbers["pieces"] != 2
