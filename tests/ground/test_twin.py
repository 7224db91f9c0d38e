"""The twin and the actions from a small hand-made PSAG: dough on a board, a rolling pin that presses
it, the hand that holds the pin."""
import numpy as np
import pytest

import psag.sim as sim
from psag.ground.actions import actuated_nodes, reference_poses, schedule, twists_from_poses
from psag.ground.config import GroundConfig
from psag.ground.errors import GroundError
from psag.ground.reference import Contact, Psag, Subtask, Track
from psag.ground.twin import Library, build_twin
from psag.shapes.library import CATEGORIES, make_shape

TIMES = np.arange(11) * 0.1


def _library():
    shapes = [make_shape(c, 7919, 256) for c in ("dough", "rolling_pin", "board")]
    return Library(np.stack([s.points for s in shapes]), [s.category for s in shapes],
                   np.array([s.seed for s in shapes]), [s.size for s in shapes])


def _track(node, label, role, category, index, positions, scale, receptacle=None):
    T = np.tile(np.eye(4), (len(positions), 1, 1))
    T[:, :3, 3] = positions
    return Track(node, label, role, None, category, index, receptacle, np.arange(len(positions)),
                 TIMES[: len(positions)], T, np.tile(scale, (len(positions), 1)))


def _psag(pin_moves=True):
    lib = _library()
    d = lib.points[0]
    dough_scale = d.max(0) - d.min(0)
    z_pin = np.linspace(0.09, 0.06, len(TIMES)) if pin_moves else np.full(len(TIMES), 0.09)
    tracks = {
        "dough": _track("dough", "dough", "object", "dough", 0, np.tile([0, 0, 0.015 + dough_scale[2] / 2], (11, 1)),
                        dough_scale, "board"),
        "rolling_pin": _track("rolling_pin", "rolling_pin", "tool", "rolling_pin", 1,
                              np.stack([np.zeros(11), np.zeros(11), z_pin], 1), lib.points[1].max(0) - lib.points[1].min(0),
                              "board"),
        "board": _track("board", "board", "receptacle", "board", 2, np.zeros((11, 3)), np.array([0.3, 0.2, 0.015])),
        "hand": _track("hand", "hand", "hand", None, None, np.stack([np.zeros(11), np.full(11, 0.15), z_pin], 1),
                       np.array([0.08, 0.04, 0.03])),
    }
    top = tracks["dough"].T[0, :3, 3] + [0, 0, dough_scale[2] / 2]
    contacts = [Contact(f, "rolling_pin", "dough", top[None], None) for f in range(5, 11)]
    contacts += [Contact(f, "hand", "rolling_pin", np.zeros((1, 3)), None) for f in range(11)]
    subs = [Subtask(0, 0, 5, 0.0, 0.5, "approach", "start", None, None, 5, [("rolling_pin", "dough")]),
            Subtask(1, 5, 11, 0.5, 1.1, "press", "contact_made", "rolling_pin", "dough", 10, [("rolling_pin", "dough")])]
    return Psag("roll_test", TIMES, tracks, contacts, [], subs), lib


def test_actuated_nodes_are_the_moving_tools_touching_material():
    psag, _ = _psag()
    assert actuated_nodes(psag, 0.01, 0.0) == ["rolling_pin"]


def test_no_actuated_node_is_a_clear_error():
    psag, _ = _psag(pin_moves=False)
    with pytest.raises(GroundError, match="roll_test.*no actuated node"):
        actuated_nodes(psag, 0.01, 0.0)


def test_a_hand_that_wields_the_tool_acts_through_it():
    """The pin's hand grazes the dough in two frames: it still wields the pin (11 frames of contact),
    so it is neither actuated nor in the twin."""
    psag, lib = _psag()
    psag.contacts += [Contact(f, "hand", "dough", np.zeros((1, 3)), None) for f in (8, 9)]
    assert actuated_nodes(psag, 0.01, 0.0) == ["rolling_pin"]
    tw = build_twin(psag, GroundConfig(res=16, particles=400), lib, ["rolling_pin"], 0.0, 0.0)
    assert "hand" not in tw.colliders


def test_a_hand_that_holds_the_material_is_actuated_beside_the_tool():
    """A hand that holds the dough (in contact with it in every frame, with the pin in a few) and
    moves is driven, as the avocado's holding hand is."""
    psag, _ = _psag()
    psag.contacts = [c for c in psag.contacts if "hand" not in (c.src, c.dst)]
    psag.contacts += [Contact(f, "hand", "dough", np.zeros((1, 3)), None) for f in range(11)]
    psag.contacts += [Contact(f, "hand", "rolling_pin", np.zeros((1, 3)), None) for f in (3, 4)]
    assert actuated_nodes(psag, 0.01, 0.0) == ["hand", "rolling_pin"]


def test_no_material_is_a_clear_error_that_names_a_deformable_tool():
    """A PSAG whose only deformable-category node is the hand's tool has no material to ground."""
    psag, _ = _psag()
    d = psag.tracks["dough"]
    psag.tracks["dough"] = Track(**{**d.__dict__, "role": "tool"})
    with pytest.raises(GroundError, match="roll_test.*no material.*dough is of a deformable category"):
        actuated_nodes(psag, 0.01, 0.0)


def test_twin_from_the_psag_alone():
    psag, lib = _psag()
    cfg = GroundConfig(res=16, particles=400)
    tw = build_twin(psag, cfg, lib, ["rolling_pin"], 0.0, 0.0)
    assert tw.bodies == {"dough": "dough"}
    assert tw.actuated == ["rolling_pin"]
    assert tw.colliders["rolling_pin"].kinematic and not tw.colliders["board"].kinematic
    assert "hand" not in tw.colliders                        # it only holds the pin
    body = tw.scene.bodies[0]
    assert body.material.model == sim.MATERIALS["dough"].model
    assert body.material.density == pytest.approx(sim.MATERIALS["dough"].density * cfg.mass_scale)
    assert tw.scene.config.gravity[2] == pytest.approx(-9.81 / cfg.mass_scale)
    # particles fill the dough's retrieved shape at its pose and size, above the board
    ext = body.points.max(0) - body.points.min(0)
    np.testing.assert_allclose(ext, psag.tracks["dough"].scale[0], rtol=0.25)
    assert body.points[:, 2].min() > 0.015 - 1e-3
    assert 200 < len(body.points) < 1200
    # the box floor is the table top; the time step divides the action step
    c = tw.scene.config
    assert c.box_lo[2] + c.bound * c.dx == pytest.approx(0.0)
    assert c.substeps * c.dt == pytest.approx(cfg.action_dt)


def test_a_material_node_below_the_twin_s_resolution_is_left_out_with_a_note():
    """A stray 2 mm crumb fitted inside the board (e.g. an unlinked piece seen through noisy depth)
    holds no particle: the twin simulates the dough alone and says why; a PSAG whose only material
    holds none is an error."""
    psag, lib = _psag()
    crumb = _track("dough_7", "dough", "other", "dough", 0, np.tile([0.05, 0.0, 0.0], (11, 1)), np.full(3, 0.002))
    psag.tracks["dough_7"] = crumb
    cfg = GroundConfig(res=16, particles=400)
    tw = build_twin(psag, cfg, lib, ["rolling_pin"], 0.0, 0.0)
    assert tw.bodies == {"dough": "dough"} and [b.name for b in tw.scene.bodies] == ["dough"]
    assert any(n.startswith("dough_7: its shape holds no particle") for n in tw.notes)
    del psag.tracks["dough"]
    with pytest.raises(GroundError, match="roll_test.*no material node \\(dough_7\\) holds a particle"):
        build_twin(psag, cfg, lib, ["rolling_pin"], 0.0, 0.0)


def test_reference_twists_follow_the_reference():
    psag, _ = _psag()
    sched = schedule(psag, 0.2)
    P = reference_poses(psag, "rolling_pin", sched.times(), 0.0)
    tw = twists_from_poses(P, sched.dt)
    # the pin descends 3 cm over 1 s
    np.testing.assert_allclose(tw[:, 2], -0.03, atol=1e-9)
    assert list(sched.subtask_of_step) == [0, 0, 1, 1, 1]


def test_a_still_receptacles_fit_errors_do_not_move_the_tool():
    """The board's per-frame fit turns by quarter turns (a near-square box fits either way); the
    twin holds the board still, so the pin's reference is its own track, unturned."""
    from scipy.spatial.transform import Rotation

    psag, _ = _psag()
    board = psag.tracks["board"]
    T = board.T.copy()
    T[2::4, :3, :3] = Rotation.from_euler("z", 90, degrees=True).as_matrix()
    psag.tracks["board"] = Track(**{**board.__dict__, "T": T})
    times = schedule(psag, 0.2).times()
    P = reference_poses(psag, "rolling_pin", times, 0.0)
    tw = twists_from_poses(P, 0.2)
    np.testing.assert_allclose(tw[:, 3:], 0.0, atol=1e-9)
    np.testing.assert_allclose(tw[:, 2], -0.03, atol=1e-9)


def test_half_turn_fits_are_made_continuous():
    """A knife fitted edge-up in one frame (a half turn about its box's x axis) is turned back."""
    from psag.ground.reference import without_flips

    psag, _ = _psag()
    t = psag.tracks["rolling_pin"]
    centre = np.array([0.01, 0.0, 0.02])
    F = np.eye(4)
    F[:3, :3] = np.diag([1.0, -1.0, -1.0])
    F[:3, 3] = centre - F[:3, :3] @ centre
    flipped = t.T.copy()
    flipped[4] = flipped[4] @ F
    u = without_flips(Track(**{**t.__dict__, "T": flipped}), centre)
    np.testing.assert_allclose(u.T, t.T, atol=1e-12)


def test_force_scene_measures_the_true_mass():
    """A pusher sets a free block moving (no gravity, no walls near): the impulse on the pusher is
    minus the block's momentum, exactly, in the twin's mass-scaled scene and in its force scene;
    only the force scene's is one the block's true mass can give."""
    import dataclasses

    from psag.ground.twin import Twin, TwinCollider, force_scene

    k = 16.0
    cfg = dataclasses.replace(GroundConfig(), action_dt=0.05)
    jelly = sim.material("jelly")
    sc = sim.SimConfig(box_lo=(0, 0, 0), box_hi=(0.2, 0.2, 0.2), res=20, dt=0.05 / 25, substeps=25, gravity=(0, 0, 0))
    block = sim.ParticleBody.fill("block", dataclasses.replace(jelly, density=jelly.density * k),
                                  [sim.Shape.box((0.02, 0.02, 0.02))], pos=(0.1, 0.1, 0.1), spacing=sc.dx / 2, seed=0)
    pusher = sim.Collider("pusher", [sim.Shape.box((0.008, 0.03, 0.03))], pos=(0.072, 0.1, 0.1), push_out=False)
    scene = sim.Scene(sc, [block], [pusher])
    twin = Twin("push", scene, 0.0, {"block": "jelly"}, {"pusher": TwinCollider("pusher", True, pusher)}, ["pusher"], k)
    tw = np.zeros((1, 1, 6))
    tw[0, 0, 0] = 0.1
    true_mass = None
    impulses = {}
    for name, s in (("scaled", scene), ("force", force_scene(twin, cfg))):
        sm = sim.Simulator(s)
        r = sm.rollout(tw)
        momentum = (sm.particle_mass[:, None] * r.states[0].v).sum(0)
        impulse = r.wrench[0, 0, :3] * s.config.step_duration
        np.testing.assert_allclose(impulse, -momentum, rtol=1e-3, atol=1e-9)
        impulses[name] = impulse[0]
        if name == "force":
            true_mass = sm.particle_mass.sum()
            assert s.config.gravity == (0, 0, 0) and s.bodies[0].material.density == jelly.density
            assert s.config.dt <= cfg.cfl * s.config.dx / jelly.wave_speed + 1e-12
    # a collision gives a free body at most twice the pusher's speed: a bound for the true mass that
    # the scaled scene's impulse exceeds and the force scene's keeps
    bound = 2 * true_mass * 0.1
    assert -impulses["scaled"] > bound >= -impulses["force"] > 0


def test_a_wall_thickened_past_its_shape_at_a_coarse_grid_becomes_the_node_s_box():
    """A carton at a 5 cm grid: its wall, thickened to what the grid resolves, would pass its half width
    (open3d refuses the mesh); the collider is the box of the node's size, with a note saying why."""
    from psag.ground.twin import collider_shapes
    carton = make_shape("carton", 7919, 256)
    lib = Library(carton.points[None], ["carton"], np.array([carton.seed]), [carton.size])
    scale = carton.points.max(0) - carton.points.min(0)
    track = _track("carton", "carton", "tool", "carton", 0, np.zeros((3, 3)), scale)
    notes = []
    shapes, cavity = collider_shapes(track, lib, 0.05, 1.0, notes)
    assert cavity is None and [s.kind for s in shapes] == ["box"]
    assert len(notes) == 1 and "does not resolve" in notes[0]


def test_smoothing_keeps_the_bottom_of_a_stroke():
    """A knife descends 6 cm at 7 mm a frame, rests two frames on the board and lifts 3 cm; its fits
    are noisy by 2 mm. Smoothed, its lowest point stays within 3 mm of the true one, where a
    Gaussian of the same sigma leaves it about 1 cm above (enough for a cut to fail), and the track
    is closer to the truth than the Gaussian's."""
    from scipy.ndimage import gaussian_filter1d

    z = np.array([0.065, 0.065, 0.065, 0.065, 0.058, 0.051, 0.044, 0.037, 0.030, 0.023, 0.016, 0.009, 0.004,
                  0.004, 0.034])
    n = len(z)
    noisy = z + np.random.default_rng(0).normal(0, 0.002, n)
    t = _track("knife", "knife", "tool", "knife", 1, np.stack([np.zeros(n), np.zeros(n), noisy], 1), np.ones(3))
    t = Track(**{**t.__dict__, "times": np.arange(n) * 0.1})
    s = t.smoothed(2.0).T[:, 2, 3]
    g = gaussian_filter1d(noisy, 2.0, mode="nearest")
    assert abs(s.min() - z.min()) < 0.003
    assert g.min() - z.min() > 0.008
    assert np.sqrt(np.mean((s - z) ** 2)) < 0.6 * np.sqrt(np.mean((g - z) ** 2))


def test_a_thin_support_is_thickened_downward():
    """The board (1.5 cm) is thinner than two cells of the twin: its slab grows downward to two
    cells, its top face where its retrieved shape has it (material rests on it, does not sink
    through)."""
    from psag.geometry import quat_to_matrix
    from psag.ground.twin import collider_shapes

    psag, lib = _psag()
    cfg = GroundConfig(res=16, particles=400)
    tw = build_twin(psag, cfg, lib, ["rolling_pin"], 0.0, 0.0)
    dx = tw.dx
    assert 0.015 < cfg.min_tool_cells * dx
    T = psag.tracks["board"].T[0]

    def slabs(shapes):
        out = []
        for sh in shapes:
            R = T[:3, :3] @ quat_to_matrix(sh.quat)
            c = T[:3, :3] @ np.asarray(sh.pos) + T[:3, 3]
            h = (np.abs(R) @ np.asarray(sh.params[:3]))[2]
            out.append((c[2] + h, 2 * h))
        return out

    before = slabs(collider_shapes(psag.tracks["board"], lib, dx, cfg.min_tool_cells, [])[0])
    after = slabs(tw.colliders["board"].collider.shapes)
    assert before[0][1] == pytest.approx(0.015, abs=1e-6)
    assert after[0][1] == pytest.approx(cfg.min_tool_cells * dx)
    assert after[0][0] == pytest.approx(before[0][0], abs=1e-9)
    assert any("board: a support" in n for n in tw.notes)
