"""Trials: the variation is the seed's alone and stays within its ranges; varied_spec moves the
objects of interest rigidly and leaves clutter where it was."""
import dataclasses

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from psag.corpus.scene import load_spec
from psag.execute.config import ExecuteConfig, VariationRanges
from psag.execute.trials import draw_variation, moved_objects, trials_of, varied_spec


def test_variation_is_deterministic_from_the_seed_and_within_ranges():
    cfg = ExecuteConfig(variation=VariationRanges(shift_m=0.03, yaw_deg=10.0, E=(0.5, 2.0), yield_stress=(0.8, 1.2)))
    vs = [draw_variation(cfg, s) for s in range(200)]
    assert vs[7] == draw_variation(cfg, 7)                         # same seed, same variation
    assert draw_variation(dataclasses.replace(cfg, seed=1), 7) != vs[7]
    assert len({v.camera_seed for v in vs}) == 200
    shift = np.array([v.shift_m for v in vs])
    yaw = np.array([v.yaw_deg for v in vs])
    fe = np.array([v.material["E"] for v in vs])
    fy = np.array([v.material["yield_stress"] for v in vs])
    assert np.all(np.abs(shift) <= 0.03) and np.all(np.abs(yaw) <= 10.0)
    assert np.all((fe >= 0.5) & (fe <= 2.0)) and np.all((fy >= 0.8) & (fy <= 1.2))
    assert shift.std() > 0.01 and yaw.std() > 3.0                  # actually varied


def test_trials_have_ids_seeds_and_tasks_of_their_scene():
    cfg = ExecuteConfig(scenes=("cutting_vegetable_banana", "slicing_pizza_large"), trials_per_scene=3)
    ts = trials_of(cfg)
    assert [t.id for t in ts] == ["cutting_vegetable_banana-s200", "cutting_vegetable_banana-s201",
                                  "cutting_vegetable_banana-s202", "slicing_pizza_large-s900",
                                  "slicing_pizza_large-s901", "slicing_pizza_large-s902"]
    assert {t.task for t in ts} == {"cutting_vegetable", "slicing_pizza"}
    # a trial is the same whichever scenes the profile runs
    alone = trials_of(dataclasses.replace(cfg, scenes=("slicing_pizza_large",)))
    assert alone == ts[3:]


def _by_name(spec):
    return {o.name: o for o in spec.objects}


@pytest.mark.parametrize("scene", ["cutting_avocado_firm", "cutting_vegetable_banana", "pouring_liquid_tall_cup"])
def test_varied_spec_moves_object_and_receptacle_rigidly_and_leaves_clutter(scene):
    spec = load_spec(f"test/{scene}")
    v = draw_variation(ExecuteConfig(), 3)
    out = varied_spec(spec, v)
    a, b = _by_name(spec), _by_name(out)
    moved = set(moved_objects(spec))
    assert {o.name for o in spec.objects if o.role in ("object", "receptacle") and o.fills is None} <= moved
    for name in a:
        if name not in moved:
            assert b[name].pos == a[name].pos and b[name].rpy_deg == a[name].rpy_deg, name
    # every moved object: the same rigid motion (yaw about the pivot's vertical axis, then the shift)
    Rz = Rotation.from_euler("z", v.yaw_deg, degrees=True)
    pivot = next(np.asarray(a[n].pos) for n in moved if a[n].role == "object" or scene.startswith("pouring"))
    for name in moved:
        want = pivot + Rz.apply(np.asarray(a[name].pos) - pivot) + [v.shift_m[0], v.shift_m[1], 0.0]
        np.testing.assert_allclose(b[name].pos, want, atol=1e-8)
        R_new = Rotation.from_euler("xyz", b[name].rpy_deg, degrees=True).as_matrix()
        R_want = (Rz * Rotation.from_euler("xyz", a[name].rpy_deg, degrees=True)).as_matrix()
        np.testing.assert_allclose(R_new, R_want, atol=1e-9)
    # pairwise distances among the moved objects are kept (rigid)
    names = sorted(moved)
    for i in names:
        for j in names:
            assert abs(np.linalg.norm(np.subtract(a[i].pos, a[j].pos)) - np.linalg.norm(np.subtract(b[i].pos, b[j].pos))) < 1e-8


def test_varied_material_scales_E_and_yield_stress_of_the_body():
    import psag.sim as sim
    spec = load_spec("test/cutting_vegetable_banana")
    v = draw_variation(ExecuteConfig(), 5)
    m0, m1 = _by_name(spec)["banana"].material, _by_name(varied_spec(spec, v))["banana"].material
    assert m1["E"] == pytest.approx(float(m0["E"]) * v.material["E"])
    assert m1["yield_stress"] == pytest.approx(float(m0["yield_stress"]) * v.material["yield_stress"])
    # a preset's own value when the spec names none (the stiff dough: play_dough's E)
    d0 = _by_name(load_spec("test/rolling_dough_stiff"))["dough"].material
    d1 = _by_name(varied_spec(load_spec("test/rolling_dough_stiff"), v))["dough"].material
    assert "E" not in d0 and d1["E"] == pytest.approx(sim.material("play_dough").E * v.material["E"])
