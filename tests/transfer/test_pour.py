"""A pour aims at its receptacle: the carton leans toward the cup's axis, its lip's path kept; only a PSAG
whose tool delivers a flowing material into its receptacle is aimed."""
import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from psag.transfer.pour import toward
from psag.transfer.retarget import delivers_into, flowing


def _pour(lean_deg: float, tilts_deg, lip_xy=(0.0, 0.0)):
    """Carton poses (origin at the lip, z up its axis) tilting by tilts_deg toward the heading lean_deg."""
    X = np.tile(np.eye(4), (len(tilts_deg), 1, 1))
    for k, t in enumerate(tilts_deg):
        X[k, :3, :3] = (Rotation.from_euler("z", lean_deg, degrees=True)
                        * Rotation.from_euler("y", t, degrees=True)).as_matrix()    # +x lean turned by lean_deg
        X[k, :3, 3] = [lip_xy[0], lip_xy[1], 0.13 - 0.0002 * k]
    return X


def _lean(X):
    z = X[:, :3, 2][:, :2]
    return np.degrees(np.arctan2(z[:, 1], z[:, 0]))


@pytest.mark.parametrize("cup_at_deg", [90.0, -150.0, 10.0])
def test_the_pour_leans_toward_the_receptacle_axis_and_the_lip_stays(cup_at_deg):
    tilts = [5, 20, 60, 110, 125, 125, 120]
    X = _pour(0.0, tilts)                      # leaning toward +x
    a = np.radians(cup_at_deg)
    cup = np.array([0.04 * np.cos(a), 0.04 * np.sin(a), 0.05])
    Y, turn = toward(X, cup)
    assert turn == pytest.approx(cup_at_deg, abs=1e-6)
    np.testing.assert_allclose(_lean(Y)[2:], cup_at_deg, atol=1e-6)
    np.testing.assert_allclose(Y[:, :3, 3], X[:, :3, 3])                  # the lip's path as the map put it
    np.testing.assert_allclose(np.degrees(np.arccos(Y[:, 2, 2])), tilts, atol=1e-6)   # tilts kept


def test_a_path_that_never_tilts_far_is_not_a_pour():
    X = _pour(0.0, [0, 5, 10, 20])
    Y, turn = toward(X, np.array([0.0, 0.05, 0.05]))
    assert turn == 0.0
    np.testing.assert_array_equal(Y, X)


def test_the_pour_heading_is_the_mean_over_the_most_tilted_poses():
    # the lip moves across the cup while pouring: the lean that aims from each pouring pose differs; the one
    # turn is their circular mean, and poses tilted less than 3/4 of the most do not count
    X = _pour(0.0, [10, 40, 120, 120])
    X[2, :2, 3], X[3, :2, 3] = [0.0, -0.03], [0.03, 0.0]
    Y, turn = toward(X, np.array([0.0, 0.0, 0.05]))
    assert turn == pytest.approx(135.0, abs=1e-6)       # mean of 90 (from (0,-3)) and 180 (from (3,0))


def _edge(frame, a, b):
    return {"frame": frame, "src": a, "dst": b, "relation": "contact", "contact": True}


def test_a_liquid_touching_the_carton_then_the_cup_is_delivered_into_it():
    nodes = [{"node": "liquid", "material": "water"}, {"node": "dough", "material": "dough"},
             {"node": "carton", "material": None}]
    fl = flowing(nodes)
    assert fl == {"liquid"}
    pour = [_edge(30, "carton", "liquid"), _edge(35, "cup", "liquid")]
    assert delivers_into(pour, "carton", "cup", fl)
    assert not delivers_into([_edge(30, "liquid", "cup"), _edge(35, "carton", "liquid")], "carton", "cup", fl)
    # a dough on its board before the pin comes is not delivered, nor is anything that is not flowing
    assert not delivers_into([_edge(0, "board", "dough"), _edge(10, "pin", "dough")], "pin", "board", fl)
    assert not delivers_into([_edge(5, "pin", "dough"), _edge(10, "board", "dough")], "pin", "board", fl)
