"""Each method's program on a small hand-built vegetable cut: its tool path is what the method says."""
import numpy as np
import pytest

from psag.execute.methods import METHODS, MethodError
from tests.execute.methods import cases as C

MOVE = C.pose([0.03, -0.02, 0.0], 10.0)          # the test objects shifted and turned 10 degrees about z
HOME = C.pose([0.5, 0.0, 0.01])                  # where the test board lies in the cell


@pytest.fixture(scope="module")
def setup(tmp_path_factory):
    from psag.execute.methods.irl import start_orientation

    tmp = tmp_path_factory.mktemp("methods")
    lib = C.library(tmp / "shapes")
    cfg = C.transfer_config()
    R = start_orientation(C.context(tmp, "probe", C.scene_model(lib, HOME), tmp, lib, tmp / "shapes", cfg))
    demo = C.write_psag(tmp / "demo", C.knife_path(R), force=True)
    return tmp, lib, cfg, R, demo


def run(setup, method, M_board=HOME, demo=None, scale=(1.0, 1.0, 1.0), params=None, name=None):
    tmp, lib, cfg, _, demo0 = setup
    ctx = C.context(tmp, name or method, C.scene_model(lib, M_board, scale), demo or demo0, lib, tmp / "shapes", cfg,
                    params)
    return METHODS[method](ctx)


def mounted(cfg):
    """The knife's mount (robot tool frame in the category frame): tool_pose = X_category @ mount."""
    from psag.geometry import pose_matrix, quat_euler_deg
    m = cfg.tools["knife"]
    return pose_matrix(m.pos, quat_euler_deg(m.rpy_deg))


def key_origins(mp, cfg):
    """The knife's category-frame origin at the program's key steps (cell): the key poses, within the
    tool's travel in one control step (a key's time falls between steps)."""
    ap = C.tool_arm(mp)
    X = ap.tool_pose[mp.notes["key_steps"]] @ np.linalg.inv(mounted(cfg))
    return X[:, :3, 3]


def step_travel(cfg):
    return cfg.max_tool_speed_m_s * cfg.robot.control_dt


@pytest.mark.parametrize("method", ["yodo", "psag"])
def test_object_relative_paths_move_with_the_test_object(setup, method):
    a = run(setup, method, name=f"{method}_a")
    b = run(setup, method, HOME @ MOVE, name=f"{method}_b")
    A, B = C.tool_arm(a).tool_pose, C.tool_arm(b).tool_pose
    assert A.shape == B.shape
    # the same path in the moved board's frame: B = (MOVE) A, poses of the commanded tool frame
    W = HOME @ MOVE @ np.linalg.inv(HOME)
    np.testing.assert_allclose(np.einsum("ij,njk->nik", W, A), B, atol=1e-6)
    # force targets (PSAG only) turn with the object
    np.testing.assert_allclose(C.tool_arm(a).force @ W[:3, :3].T, C.tool_arm(b).force, atol=1e-9)
    assert a.control == ("hybrid" if method == "psag" else "position")
    assert a.contact_expected.any() and not a.contact_expected.all()


def test_psag_carries_force_targets_and_contact_normals(setup):
    mp = run(setup, "psag", params={"k2": 0.001})
    ap = C.tool_arm(mp)
    on = mp.contact_expected
    # the PSAG's contact normal (cucumber -> knife: up) and its force (1, 0, -4) N, per step in contact
    np.testing.assert_allclose(mp.contact_normal[on], np.tile([0.0, 0.0, 1.0], (on.sum(), 1)), atol=1e-9)
    inner = on & np.roll(on, 200) & np.roll(on, -200)          # away from the ends of the phase (interpolated)
    np.testing.assert_allclose(ap.force[inner], np.tile([1.0, 0.0, -4.0], (inner.sum(), 1)), atol=1e-9)
    assert np.abs(ap.force[~on]).max() < 4.0
    assert mp.notes["k2"] == 0.001
    nf = run(setup, "psag_no_force")
    assert nf.control == "position" and nf.contact_normal is None and np.abs(C.tool_arm(nf).force).max() == 0.0
    np.testing.assert_allclose(C.tool_arm(nf).tool_pose, ap.tool_pose, atol=1e-9)


def test_tf_replays_the_demo_world_path_at_the_scene_origin(setup):
    tmp, lib, cfg, R, demo = setup
    a = run(setup, "tf", name="tf_a")
    b = run(setup, "tf", HOME @ MOVE, name="tf_b")
    np.testing.assert_allclose(C.tool_arm(a).tool_pose, C.tool_arm(b).tool_pose, atol=1e-12)   # blind to the objects
    X = C.knife_path(R)
    expected = X[:, :3, 3] + np.asarray(cfg.cell.scene_origin)
    np.testing.assert_allclose(key_origins(a, cfg), expected, atol=step_travel(cfg))
    assert a.control == "position" and np.abs(C.tool_arm(a).force).max() == 0.0


def test_tf_anchors_the_demo_workspace_not_the_table_frame_origin(setup):
    """A PSAG whose table frame origin lies half a metre from the work (under the demo camera): the
    replay still starts over the scene origin's board, the path relative to the demo board kept."""
    tmp, lib, cfg, R, demo = setup
    far = C.write_psag(tmp / "demo_far", C.knife_path(R), force=True, offset=(0.45, -0.3, 0.0))
    a, near = run(setup, "tf", demo=far, name="tf_far"), run(setup, "tf", name="tf_near")
    centre = np.asarray(near.notes["workspace_centre"])           # the demo board's centre on the table
    assert np.abs(centre).max() < 1e-3                            # (its library shape's CoM, within a mm of the box's)
    np.testing.assert_allclose(a.notes["workspace_centre"], centre + [0.45, -0.3, 0.0], atol=1e-9)
    np.testing.assert_allclose(C.tool_arm(a).tool_pose, C.tool_arm(near).tool_pose, atol=1e-9)
    expected = C.knife_path(R)[:, :3, 3] - centre + np.asarray(cfg.cell.scene_origin)
    np.testing.assert_allclose(key_origins(a, cfg), expected, atol=step_travel(cfg))


def test_iw_warp_maps_contacts_onto_a_scaled_object_and_the_path_follows(setup):
    from psag.execute.methods.common import retargeted
    from psag.execute.methods.iw import com_frame, contact_points, warped_tool_path

    tmp, lib, cfg, R, demo = setup
    S = np.array([1.3, 1.15, 1.0])
    ctx = C.context(tmp, "iw_scaled", C.scene_model(lib, HOME, S), demo, lib, tmp / "shapes", cfg)
    rt = retargeted(ctx, demo)
    X, warp, _ = warped_tool_path(ctx, rt)
    c0 = com_frame(rt.demo.anchor_frame)[:3, 3]        # the demo board's centre (its frame is unrotated)
    # the demo's contact points, relative to the board's centre, land on the scaled points
    contacts = contact_points(demo, "knife", np.arange(C.FRAMES))
    for k, P in contacts.items():
        local = P - c0
        np.testing.assert_allclose(warp.points(local), local * S, atol=0.002, err_msg=f"frame {k}")
    # the knife's path in contact frames: carried by its contact region's rigid fit, i.e. moved with the
    # region's centroid (scaled) while keeping its offset to it (the knife does not change size)
    Xd = C.knife_path(R)
    for k, P in contacts.items():
        c = P.mean(0) - c0
        want = HOME[:3, 3] + c * S + (Xd[k, :3, 3] - P.mean(0))
        np.testing.assert_allclose(X[k, :3, 3], want, atol=0.002, err_msg=f"frame {k}")
    mp = METHODS["iw"](ctx)
    assert mp.control == "position" and mp.contact_normal is None
    # the program's key poses are those warped poses
    np.testing.assert_allclose(key_origins(mp, cfg), X[:, :3, 3], atol=step_travel(cfg))
    # an unscaled test object: the warp is the identity, the path the rigidly carried demo path
    ctx1 = C.context(tmp, "iw_same", C.scene_model(lib, HOME), demo, lib, tmp / "shapes", cfg)
    X1, _, _ = warped_tool_path(ctx1, retargeted(ctx1, demo))
    np.testing.assert_allclose(X1[:, :3, 3], Xd[:, :3, 3] - c0 + HOME[:3, 3], atol=1e-3)


@pytest.mark.parametrize("method", ["psag", "yodo", "iw", "irl", "psag_no_force"])
def test_an_unmatched_anchor_is_a_method_error(setup, method):
    tmp, lib, cfg, _, demo = setup
    model = C.scene_model(lib, HOME, board=False)      # no board, nothing of its size: the cucumber only
    ctx = C.context(tmp, f"{method}_none", model, demo, lib, tmp / "shapes", cfg)
    with pytest.raises(MethodError, match=f"{method}: no 'board'"):
        METHODS[method](ctx)


def test_unreachable_poses_are_a_method_error(setup):
    far = C.pose([1.4, 0.0, 0.01])                      # beyond the arm's reach
    with pytest.raises(MethodError, match="yodo: key pose 0 .*unreachable"):
        run(setup, "yodo", far, name="yodo_far")


def test_registry_names_every_method():
    assert sorted(METHODS) == sorted(["psag", "psag_no_contact", "psag_no_ref", "psag_no_force", "yodo", "tf", "irl",
                                      "iw"])


def test_an_ungrounded_video_fails_the_psag_methods_and_not_the_baselines(setup):
    import dataclasses
    tmp, lib, cfg, _, demo = setup
    ctx = dataclasses.replace(C.context(tmp, "ungrounded", C.scene_model(lib, HOME), demo, lib, tmp / "shapes", cfg),
                              demo_psag=tmp / "ground" / "not_grounded")
    for method in ("psag", "psag_no_force"):
        with pytest.raises(MethodError, match=f"{method}: no grounded PSAG at"):
            METHODS[method](ctx)
    assert METHODS["yodo"](ctx).control == "position"   # the graph PSAG alone: the baseline still has its program


def test_yodo_keeps_the_knifes_heights_over_a_board_half_as_thick(setup):
    """The test board is 1 cm thick where the video's was 2 cm (a flat object's thickness is what its
    perception knows least): the knife path keeps its heights over the board's top, not half of them, and
    every key pose is reached (a program is made)."""
    from psag.execute.methods.common import retargeted

    tmp, lib, cfg, R, demo = setup
    mp = run(setup, "yodo", scale=(1.0, 1.0, 0.5), name="yodo_thin")
    X = C.knife_path(R)
    # the boards' boxes: the video's as the transfer reads its node (the library shape's box at the node's
    # extents, about its CoM), the cell's as fitted (centred at HOME, half as thick)
    f = retargeted(C.context(tmp, "yodo_thin_probe", C.scene_model(lib, HOME, (1.0, 1.0, 0.5)), demo, lib,
                             tmp / "shapes", cfg), demo).demo.anchor_frame
    centre = f.world_from_object[:3, :3] @ f.com + f.world_from_object[:3, 3]
    demo_top, test_top = centre[2] + f.extents[2] / 2, HOME[2, 3] + 0.5 * C.BOARD[2] / 2
    assert np.all(X[:, 2, 3] >= demo_top - 1e-9)            # every frame is at or over the board's top
    expected = X[:, :3, 3] - centre + HOME[:3, 3]             # x, y: the same offsets on a board of the same length
    expected[:, 2] = test_top + (X[:, 2, 3] - demo_top)
    np.testing.assert_allclose(key_origins(mp, cfg), expected, atol=step_travel(cfg) + 1e-6)
    assert mp.notes["program"]["ik_success_rate"] == 1.0
