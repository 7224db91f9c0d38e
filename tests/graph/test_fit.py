"""Poses: ICP recovers a known rigid transform; the OBB-seeded fit finds it from scratch."""
import numpy as np
from scipy.spatial.transform import Rotation

from psag.graph.fit import fit_rigid, icp, obb, principal_pose
from tests.graph.scenes import box_points


def _l_shape() -> np.ndarray:
    """An asymmetric L of two boxes: no symmetry, so the pose is unique."""
    return np.vstack([box_points((0, 0, 0), (0.12, 0.03, 0.02), 0.003), box_points((0, 0.03, 0), (0.03, 0.08, 0.02), 0.003)])


def _pose(rotvec, t) -> np.ndarray:
    T = np.eye(4)
    T[:3, :3], T[:3, 3] = Rotation.from_rotvec(rotvec).as_matrix(), t
    return T


def test_icp_recovers_a_known_transform_from_a_nearby_start():
    model = _l_shape()
    T_true = _pose([0.3, -0.2, 0.5], [0.1, -0.05, 0.2])
    observed = model @ T_true[:3, :3].T + T_true[:3, 3]
    observed = observed[observed @ np.array([0.3, 0.3, 0.9]) > np.median(observed @ np.array([0.3, 0.3, 0.9]))]  # half seen
    T_init = T_true @ _pose([0.05, 0.03, -0.04], [0.004, -0.003, 0.002])
    T, res = icp(observed, model, T_init, max_distance=0.02, iterations=60)
    assert res < 1e-4
    np.testing.assert_allclose(T, T_true, atol=1e-4)


def test_fit_rigid_finds_the_pose_from_the_oriented_box_alone():
    model = _l_shape()
    rng = np.random.default_rng(3)
    T_true = _pose([1.2, 0.4, -2.0], [0.3, 0.1, 0.05])
    observed = model @ T_true[:3, :3].T + T_true[:3, 3] + rng.normal(scale=0.0005, size=model.shape)
    fit = fit_rigid(observed, model, None, max_distance=0.02, iterations=60)
    angle = np.degrees(Rotation.from_matrix(fit.T[:3, :3] @ T_true[:3, :3].T).magnitude())
    assert angle < 1.0
    assert np.linalg.norm(fit.T[:3, 3] - T_true[:3, 3]) < 0.002


def test_oriented_box_of_a_rotated_box_gives_its_extents_and_axes():
    pts = box_points((-0.05, -0.02, -0.01), (0.05, 0.02, 0.01), 0.002)
    R = Rotation.from_rotvec([0.2, 0.5, -0.3]).as_matrix()
    c, A, ext = obb(pts @ R.T + [1, 2, 3])
    np.testing.assert_allclose(ext, [0.1, 0.04, 0.02], atol=1e-6)
    np.testing.assert_allclose(np.abs(A.T @ R), np.eye(3), atol=1e-4)
    np.testing.assert_allclose(c, [1, 2, 3], atol=1e-6)
    _, P, pext, _ = principal_pose(pts @ R.T)
    np.testing.assert_allclose(np.abs(P.T @ R), np.eye(3), atol=1e-3)
    assert np.linalg.det(P) > 0


def test_fit_clip_tracks_a_moving_shape_seen_from_one_side_with_noise():
    """A clip of 12 frames: the L turns and slides; each frame sees the half facing the camera, with
    2 mm noise. The jointly fitted track is within 2 deg and 2 mm of the truth everywhere, and
    smoother than fitting each frame alone."""
    from psag.graph.fit import fit_clip
    model = _l_shape()
    rng = np.random.default_rng(5)
    truth, observed = {}, {}
    view = np.array([0.2, -0.3, 0.93])
    for t in range(12):
        T = _pose([0.4 + 0.05 * t, -0.3, 1.0 + 0.04 * t], [0.2 + 0.004 * t, 0.05, 0.1 - 0.002 * t])
        pts = model @ T[:3, :3].T + T[:3, 3]
        pts = pts[pts @ view < np.quantile(pts @ view, 0.6)]
        truth[t], observed[t] = T, pts + rng.normal(scale=0.002, size=pts.shape)
    fits = fit_clip(observed, model, max_distance=0.02, iterations=60)
    ang = [np.degrees(Rotation.from_matrix(fits[t].T[:3, :3] @ truth[t][:3, :3].T).magnitude()) for t in truth]
    pos = [np.linalg.norm(fits[t].T[:3, 3] - truth[t][:3, 3]) for t in truth]
    assert max(ang) < 2.0 and max(pos) < 0.002
    alone = [fit_rigid(observed[t], model, None, 0.02, 60).T for t in truth]
    err_alone = np.mean([np.linalg.norm(alone[t][:3, 3] - truth[t][:3, 3]) for t in truth])
    assert np.mean(pos) <= err_alone + 1e-4


def _open_box() -> np.ndarray:
    """A carton: an open-top square box, its frame at the top's centre, z up (the category frame's up)."""
    pts = box_points((-0.035, -0.035, -0.13), (0.035, 0.035, 0.0), 0.0025)   # a grid symmetric about mid-height
    return pts[pts[:, 2] < -1e-9]


def _upright_angle(T: np.ndarray) -> float:
    return float(np.degrees(np.arccos(np.clip(T[:3, 2] @ [0, 0, 1], -1, 1))))


def test_of_fits_alike_the_upright_one_wins_and_a_better_fit_upside_down_still_does():
    """Seen from the side, a band of two side walls (symmetric about the box's mid-height) fits the
    upright carton and its upside-down twin exactly alike (the half-turn about the horizontal
    diagonal maps the band onto itself); with the world's up given the fit is upright. Turned over
    with its (closed) bottom seen on top, the upside-down fit is far better and wins against the prior."""
    from psag.graph.fit import fit_clip, residual
    model = _open_box()
    T_true = _pose([0, 0, 0.4], [0.2, 0.1, 0.13])
    world = model @ T_true[:3, :3].T + T_true[:3, 3]
    local = model
    band = (np.abs(local[:, 2] + 0.065) < 0.04) & ((local[:, 0] < -0.034) | (local[:, 1] < -0.034))
    observed = world[band]
    twin = T_true.copy()        # the half-turn about the diagonal through the mid-height
    flip = np.array([[0, 1, 0], [1, 0, 0], [0, 0, -1.0]])
    centre = np.array([0, 0, -0.065])
    twin[:3, :3] = T_true[:3, :3] @ flip
    twin[:3, 3] = T_true[:3, :3] @ (centre - flip @ centre) + T_true[:3, 3]
    assert abs(residual(observed, model, twin) - residual(observed, model, T_true)) < 1e-6   # a true tie
    up = np.array([0.0, 0.0, 1.0])
    fit = fit_clip({0: observed}, model, 0.02, 60, up=up)[0]
    assert _upright_angle(fit.T) < 2.0
    assert fit.residual < 5e-4
    # upside down, its bottom on top in view: the fit must say upside down, prior or not
    T_over = _pose([np.pi, 0, 0], [0.2, 0.1, 0.0]) @ _pose([0, 0, 0.4], [0, 0, 0])
    over = model @ T_over[:3, :3].T + T_over[:3, 3]
    seen = (local[:, 2] < -0.127) | (((local[:, 0] < -0.034) | (local[:, 1] < -0.034)) & (local[:, 2] < -0.03))
    fit = fit_clip({0: over[seen]}, model, 0.02, 60, up=up)[0]
    assert _upright_angle(fit.T) > 178.0
    assert fit.residual < 5e-4


def test_the_support_s_pose_is_its_plane_and_its_seen_spread():
    """A patch of a table top (0.4 x 0.2 m, turned 30 deg about z, a little sampling noise): z is the
    world's up, x the long side, the extents the patch's; the sign of x follows the previous frame's."""
    from psag.graph.fit import upright_pose
    rng = np.random.default_rng(0)
    u, v = rng.uniform(-0.2, 0.2, 2000), rng.uniform(-0.1, 0.1, 2000)
    a = np.radians(30)
    pts = np.stack([u * np.cos(a) - v * np.sin(a) + 0.3, u * np.sin(a) + v * np.cos(a) - 0.1,
                    rng.normal(scale=0.001, size=2000)], axis=1)
    c, axes, ext, lo = upright_pose(pts, np.array([0.0, 0.0, 1.0]))
    np.testing.assert_allclose(axes[:, 2], [0, 0, 1])
    assert abs(abs(axes[:, 0] @ [np.cos(a), np.sin(a), 0]) - 1) < 1e-3
    assert np.isclose(np.linalg.det(axes), 1.0)
    np.testing.assert_allclose(ext[:2], [0.4, 0.2], atol=0.005)
    np.testing.assert_allclose(c, [0.3, -0.1, 0], atol=0.005)
    flipped = axes @ np.diag([-1.0, -1.0, 1.0])
    assert upright_pose(pts, np.array([0.0, 0.0, 1.0]), flipped)[1][:, 0] @ flipped[:, 0] > 0.99


def _tipped(deg: float, at=(0.2, 0.1, 0.13)) -> np.ndarray:
    """The carton turned 0.4 rad about its axis (as above), then tipped `deg` about the world's y."""
    return _pose([0, np.radians(deg), 0], at) @ _pose([0, 0, 0.4], (0, 0, 0))


def test_a_carton_poured_is_tracked_as_it_tips_not_as_its_upside_down_twin():
    """A carton tips 20 deg a frame (0.1 s) from upright to 140 deg; every frame sees only the band of two
    side walls, which fits the carton and its upside-down twin exactly alike. Chosen upright at rest,
    the track turns with it all the way (the twin is a half-turn away), where choosing each frame
    afresh, upright first, would keep the twin from 100 deg on."""
    from psag.graph.fit import fit_clip
    model = _open_box()
    band = (np.abs(model[:, 2] + 0.065) < 0.04) & ((model[:, 0] < -0.034) | (model[:, 1] < -0.034))
    truth = {t: _tipped(20.0 * t) for t in range(8)}
    observed = {t: model[band] @ T[:3, :3].T + T[:3, 3] for t, T in truth.items()}
    fits = fit_clip(observed, model, 0.02, 60, up=np.array([0.0, 0.0, 1.0]), times={t: 0.1 * t for t in truth})
    for t, T in truth.items():
        tilt = np.degrees(np.arccos(np.clip(fits[t].T[:3, 2] @ T[:3, 2], -1, 1)))
        assert tilt < 5.0, (t, tilt)


def _tool() -> np.ndarray:
    """A flat bar whose two ends look alike (a blade and a handle the view cannot tell apart), its origin
    at the bar's centre."""
    return box_points((-0.1, -0.01, 0.0), (0.1, 0.01, 0.02), 0.004)   # a grid symmetric end for end


def test_the_ends_of_a_tool_whose_box_fits_either_way_come_from_where_the_hand_holds_it():
    """The bar fits itself turned end for end exactly, and both clips see the same points; its model's
    grasp point is at +x. Held at one end or at the other, the track has the grasp at the hand."""
    from psag.graph.fit import fit_clip
    model = _tool()
    grasp = np.array([0.09, 0.0, 0.01])
    hand = box_points((-0.02, -0.02, 0.0), (0.02, 0.02, 0.03), 0.004)
    seen = {t: _pose([0, 0, 0.3], (0.01 * t, 0.0, 0.05)) for t in range(5)}
    rng = np.random.default_rng(2)
    observed = {t: model @ T[:3, :3].T + T[:3, 3] + rng.normal(scale=0.001, size=model.shape) for t, T in seen.items()}
    for turn in (0.0, np.pi):
        truth = {t: T @ _pose([0, 0, turn], (0, 0, 0)) for t, T in seen.items()}
        hands = {t: hand + T[:3, :3] @ grasp + T[:3, 3] + [0, 0, 0.02] for t, T in truth.items() if t >= 1}
        fits = fit_clip(observed, model, 0.02, 60, up=np.array([0.0, 0.0, 1.0]), times={t: 0.1 * t for t in truth},
                        anchors=[(grasp, hands)])
        for t, T in truth.items():
            assert fits[t].T[:3, 0] @ T[:3, 0] > 0.99, (turn, t)
