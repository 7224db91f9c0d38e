"""Each task's success check on hand-built final states: the outcomes a person can tell apart by eye
(a clean cut, a tear, the knife in the pit, a spill, a separated or unflattened dough, lost contact)."""
import json

import numpy as np
import pytest

from psag.evaluate.checks import cut_surface_rms, judge
from psag.evaluate.config import SuccessBounds
from psag.evaluate.outcome import OutcomeError
from tests.evaluate.outcomes import H, collider, lattice, observables, shape, split, write

B = SuccessBounds()


# --- cutting avocado: two pieces around the pit, the knife never in it ----------------------------

PIT_C = np.array([9 * H, 6 * H, 6 * H])
PIT = collider("pit", "other", [shape("sphere", [0.015])], pos=PIT_C)


def _avocado(tmp_path, knife_min=0.001, into_pit=0, slabs=2):
    x0 = lattice(18, 12, 12)
    x0 = x0[np.linalg.norm(x0 - PIT_C, axis=1) > 0.015 + H / 2]          # the flesh around the pit
    if slabs == 2:
        x = split(x0, x0[:, 0] < PIT_C[0])                                 # cut through the pit's plane
    else:                                                                  # torn into `slabs` along x
        k = np.floor(x0[:, 0] / (18 * H / slabs))
        x = x0.copy()
        x[:, 0] += 4 * H * (k - (slabs - 1) / 2)                           # apart, away from the pit
    x[:into_pit] = PIT_C + np.arange(into_pit)[:, None] * np.array([H, 0, 0]) * 0.5
    obs = observables(obstacle_min=np.r_[np.full(20, 0.004), np.linspace(0.004, knife_min, 20)])
    return write(tmp_path / "psag", "cutting_avocado", x0, x, obs, [PIT], obstacle="pit")


def test_a_clean_cut_round_the_pit_passes(tmp_path):
    v = judge("cutting_avocado", _avocado(tmp_path), B)
    assert v.success and v.cause == ""
    assert v.numbers["pieces"] == 2 and v.numbers["particles_inside_obstacle"] == 0
    assert v.numbers["knife_obstacle_min_m"] == pytest.approx(0.001)


def test_the_knife_entering_the_pit_fails(tmp_path):
    v = judge("cutting_avocado", _avocado(tmp_path, knife_min=-0.002), B)
    assert not v.success and v.cause == "entered_pit" and v.numbers["failed"] == ["entered_pit"]
    assert v.numbers["knife_obstacle_min_m"] == pytest.approx(-0.002)


def test_flesh_pushed_into_the_pit_fails(tmp_path):
    v = judge("cutting_avocado", _avocado(tmp_path, into_pit=5), B)
    assert v.cause == "entered_pit" and v.numbers["particles_inside_obstacle"] == 5


def test_an_avocado_torn_into_many_pieces_fails(tmp_path):
    v = judge("cutting_avocado", _avocado(tmp_path, slabs=4), B)
    assert v.cause == "pieces" and v.numbers["pieces"] == 4


def test_a_mesh_pit_is_judged_by_the_knife_distance_alone(tmp_path):
    folder = _avocado(tmp_path, knife_min=-0.001)
    w = json.loads((folder / "world.json").read_text())
    w["colliders"][0]["shapes"] = [shape("mesh", [0, 0, 0, 0])]      # an egg-shaped pit: not rebuildable
    (folder / "world.json").write_text(json.dumps(w))
    v = judge("cutting_avocado", folder, B)
    assert v.cause == "entered_pit" and v.numbers["particles_inside_obstacle"] is None


def test_the_avocado_check_needs_the_knife_distance(tmp_path):
    folder = _avocado(tmp_path)
    import pyarrow.parquet as pq
    import pyarrow as pa
    pq.write_table(pa.table(observables()), folder / "observables.parquet")   # obstacle_min_m all NaN
    with pytest.raises(OutcomeError, match=r"observables\.parquet: obstacle_min_m is NaN on every step"):
        judge("cutting_avocado", folder, B)


# --- cutting vegetable: a smooth planar cut without excessive board force --------------------------

def _vegetable(tmp_path, left_of, board=3.0):
    x0 = lattice(20, 12, 8)
    left = left_of(x0)
    normal = np.array([1.0, 0.4, 0.2]) / np.linalg.norm([1.0, 0.4, 0.2])
    x = x0.copy()
    x[left] -= 4 * H * normal          # apart by more than the cut's own jags
    x[~left] += 4 * H * normal
    return write(tmp_path / "psag", "cutting_vegetable", x0, x, observables(support_force=np.linspace(0, board, 40)))


OBLIQUE = lambda x0: (x0 - [10 * H, 6 * H, 4 * H]) @ np.array([1.0, 0.4, 0.2]) < 0
# a square wave across the vegetable: three periods of +-2 spacings
JAGGED = lambda x0: x0[:, 0] < 10 * H + 2 * H * np.sign(np.sin(2 * np.pi * x0[:, 1] / (4 * H)))


def test_a_planar_oblique_cut_passes(tmp_path):
    v = judge("cutting_vegetable", _vegetable(tmp_path, OBLIQUE), B)
    assert v.success, v.numbers
    # a plane through a lattice: only the lattice's own quantisation remains
    assert v.numbers["cut_rms_spacings"] < 0.5


def test_a_jagged_cut_fails_as_rough(tmp_path):
    v = judge("cutting_vegetable", _vegetable(tmp_path, JAGGED), B)
    assert v.numbers["pieces"] == 2 and v.cause == "rough_cut"
    # the cut zig-zags +-2 spacings about its mean plane: its terraces lie 2 off it, its steps between
    assert 1.2 < v.numbers["cut_rms_spacings"] < 2.0


def test_excessive_board_force_fails(tmp_path):
    v = judge("cutting_vegetable", _vegetable(tmp_path, OBLIQUE, board=35.0), B)
    assert v.cause == "board_force" and v.numbers["peak_board_force_N"] == pytest.approx(35.0)


def test_cut_surface_of_an_axis_plane_is_exactly_flat():
    x0 = lattice(10, 6, 6).astype(float)
    labels = (x0[:, 0] > 5 * H).astype(int)
    assert cut_surface_rms(x0, labels, 1.8 * H) == pytest.approx(0.0, abs=1e-9)


# --- pouring liquid: >= 95 % in the cup, <= 5 % outside every container ---------------------------

CUP = collider("cup", "static",          # the roles world.json gives (psag.execute.world)
               [shape("cup", [0.04, 0.05, 0.004])],
               cavity=shape("cylinder", [0.036, 0.048], pos=(0, 0, 0.002)), pos=(0, 0, 0.05))
CARTON = collider("carton", "tool", [shape("tray", [0.03, 0.03, 0.05, 0.003])],
                  cavity=shape("box", [0.027, 0.027, 0.047], pos=(0, 0, 0.003)), pos=(0.2, 0, 0.2))


def _pour(tmp_path, spilled=0.0, left_in_carton=0.0):
    x = lattice(10, 10, 10, lo=(-0.025, -0.025, 0.006))
    n = len(x)
    k = int(spilled * n)
    x[:k] = np.c_[0.1 + 1.5 * H * np.arange(k) % 0.05, np.zeros(k) + 0.08, np.full(k, 0.0025)]   # on the table
    j = int(left_in_carton * n)
    x[k:k + j] = lattice(10, 10, 10, lo=(0.175, -0.025, 0.16))[:j]                            # still poured from
    x0 = lattice(10, 10, 10, lo=(0.175, -0.025, 0.16))
    return write(tmp_path / "psag", "pouring_liquid", x0, x, observables(), [CUP, CARTON])


def test_a_clean_pour_passes(tmp_path):
    v = judge("pouring_liquid", _pour(tmp_path), B)
    assert v.success and v.numbers["in_receptacle"] == 1.0 and v.numbers["outside"] == 0.0


def test_a_spill_fails(tmp_path):
    v = judge("pouring_liquid", _pour(tmp_path, spilled=0.2), B)
    assert v.cause == "spill" and v.numbers["outside"] == pytest.approx(0.2)
    assert v.numbers["failed"] == ["spill", "not_poured"]


def test_liquid_left_in_the_carton_is_not_poured_but_not_spilled(tmp_path):
    v = judge("pouring_liquid", _pour(tmp_path, left_in_carton=0.1), B)
    assert v.cause == "not_poured" and v.numbers["outside"] == 0.0
    assert v.numbers["in_receptacle"] == pytest.approx(0.9)


# --- rolling dough: contact kept, height reduced >= 30 %, one piece --------------------------------

def _dough(tmp_path, flatten=0.5, separate=False, contact=None, expected=None):
    x0 = lattice(12, 12, 6)
    c = x0.mean(0)
    x = x0.copy()
    x[:, :2] = c[:2] + (x0[:, :2] - c[:2]) / np.sqrt(flatten)        # volume kept: spread as it thins
    x[:, 2] = x0[:, 2].min() + (x0[:, 2] - x0[:, 2].min()) * flatten
    if separate:
        x = split(x, x[:, 0] < c[0], gap=6 * H)
    return write(tmp_path / "psag", "rolling_dough", x0, x, observables(contact=contact, expected=expected))


def test_a_flattened_dough_passes(tmp_path):
    v = judge("rolling_dough", _dough(tmp_path), B)
    assert v.success and v.numbers["pieces"] == 1
    assert v.numbers["reduction"] == pytest.approx(0.5, abs=0.01) and v.numbers["contact_share"] == 1.0


def test_a_separated_dough_fails(tmp_path):
    v = judge("rolling_dough", _dough(tmp_path, separate=True), B)
    assert v.cause == "pieces" and v.numbers["pieces"] == 2


def test_an_unflattened_dough_fails(tmp_path):
    v = judge("rolling_dough", _dough(tmp_path, flatten=1.0), B)
    assert v.cause == "not_flat" and v.numbers["reduction"] == pytest.approx(0.0, abs=1e-6)


def test_lost_contact_fails(tmp_path):
    contact = np.arange(40) < 20                       # the tool leaves the dough half way
    v = judge("rolling_dough", _dough(tmp_path, contact=contact), B)
    assert v.cause == "lost_contact" and v.numbers["contact_share"] == 0.5


def test_contact_counts_on_the_plans_contact_steps_only(tmp_path):
    steps = np.arange(40)
    v = judge("rolling_dough", _dough(tmp_path, contact=steps >= 10, expected=steps >= 10), B)
    assert v.success and v.numbers["contact_steps_expected"] == 30


# --- slicing pizza: two main parts, crumbs < 4 %, no excessive force -------------------------------

def _pizza(tmp_path, crumbs=0.0, quarters=False, force=1.0):
    x0 = lattice(20, 20, 2)
    c = x0.mean(0)
    x = split(x0, x0[:, 0] < c[0])
    if quarters:
        x = x.copy()
        x[x0[:, 1] < c[1], 1] -= 2 * H
        x[x0[:, 1] >= c[1], 1] += 2 * H
    k = int(round(crumbs * len(x)))
    pick = np.random.default_rng(0).choice(len(x), k, replace=False)
    x[pick] = np.c_[3 * H * np.arange(k), np.full(k, 0.2), np.full(k, 0.01)]   # scattered, each alone
    return write(tmp_path / "psag", "slicing_pizza", x0, x, observables(tool_force=np.linspace(0, force, 40)))


def test_a_pizza_in_two_parts_passes(tmp_path):
    v = judge("slicing_pizza", _pizza(tmp_path), B)
    assert v.success and v.numbers["pieces"] == 2 and v.numbers["crumbs"] == 0.0


def test_a_pizza_torn_into_crumbs_fails(tmp_path):
    v = judge("slicing_pizza", _pizza(tmp_path, crumbs=0.06), B)
    assert v.cause == "torn" and v.numbers["crumbs"] == pytest.approx(0.06, abs=0.002)
    assert v.numbers["pieces"] == 2          # the main parts are still two: the crumbs are the failure


def test_a_pizza_in_four_parts_fails(tmp_path):
    v = judge("slicing_pizza", _pizza(tmp_path, quarters=True), B)
    assert v.cause == "pieces" and v.numbers["pieces"] == 4


def test_excessive_slicing_force_fails(tmp_path):
    v = judge("slicing_pizza", _pizza(tmp_path, force=45.0), B)
    assert v.cause == "tool_force" and v.numbers["peak_tool_force_N"] == pytest.approx(45.0)


# --- runs that did not complete, and bad outcome files ---------------------------------------------

@pytest.mark.parametrize("status", ["force_limit", "no_program", "diverged", "unreachable", "error"])
def test_a_run_that_stopped_fails_with_its_status_as_cause(tmp_path, status):
    folder = write(tmp_path / "yodo", "rolling_dough", None, None, status=status, method="yodo")
    v = judge("rolling_dough", folder, B)
    assert not v.success and v.cause == status and v.detail == f"{status} at step 7"


def test_a_missing_outcome_file_is_named(tmp_path):
    folder = _dough(tmp_path)
    (folder / "observables.parquet").unlink()
    with pytest.raises(OutcomeError, match=r"observables\.parquet: missing"):
        judge("rolling_dough", folder, B)


def test_a_world_with_two_bodies_must_name_the_judged_one(tmp_path):
    folder = _dough(tmp_path)
    w = json.loads((folder / "world.json").read_text())
    w["bodies"].append(dict(w["bodies"][0], name="flour"))
    (folder / "world.json").write_text(json.dumps(w))
    with pytest.raises(OutcomeError, match=r"world\.json: 2 bodies .* no 'body'"):
        judge("rolling_dough", folder, B)
    w["body"] = "food"
    (folder / "world.json").write_text(json.dumps(w))
    assert judge("rolling_dough", folder, B).success


def test_an_unknown_status_is_refused(tmp_path):
    folder = _dough(tmp_path)
    st = json.loads((folder / "status.json").read_text())
    (folder / "status.json").write_text(json.dumps(dict(st, status="finished")))
    with pytest.raises(OutcomeError, match=r"status\.json: status 'finished' is not one of"):
        judge("rolling_dough", folder, B)
