"""A video with a known per-frame depth scale drift comes out of the depth stage consistent."""
import numpy as np
import pytest

from psag.depth.config import DepthConfig
from psag.depth.optimize import Correspondences, consistent_depth, optimize
from psag.depth.evaluate import frame_log_scale
from psag.depth.pairs import sample_pairs
from psag.depth.poses import initial_poses, keyframe_poses, moving_tracks
from psag.depth.pairs import PairFlow
from psag.perception.flow import fb_consistent, video_flows
from psag.perception.geometry import backproject, project
from tests.depth.test_losses import true_correspondences
from tests.perception.scene import K, make_scene

DRIFT = np.array([0.0, 0.06, -0.05, 0.09, 0.02, -0.07])     # log-scale per frame


def relative_poses(scene):
    return np.linalg.inv(scene.world_from_camera[0]) @ scene.world_from_camera


def test_known_drift_is_removed_with_true_correspondences():
    scene = make_scene(frames=6, card_speed=0.0, shake=0.02, seed=2)
    raw = scene.depth * np.exp(DRIFT)[:, None, None]
    corr = []
    for i, j in sample_pairs(6, (1, 2, 4)):
        x, y, _ = true_correspondences(scene, i, j)
        corr.append(Correspondences(i, j, x, y))
    cfg = DepthConfig(field_cells=0, iterations=200, points_per_pair=400, lr=0.02, refine_poses=False)
    out = optimize(raw, K, relative_poses(scene), corr, cfg, progress=False)
    before, after = frame_log_scale(raw, scene.depth), frame_log_scale(out.depth, scene.depth)
    assert before.std() == pytest.approx(DRIFT.std(), abs=1e-3)
    assert after.std() < 0.1 * before.std()
    # the anchor keeps the video's mean scale: the geometric mean of the raw drift
    assert after.mean() == pytest.approx(DRIFT.mean(), abs=0.01)
    assert out.losses[-1]["disparity"] < 0.2 * out.losses[0]["disparity"]


def test_camera_motion_from_the_static_background():
    """PnP-RANSAC on DIS flow recovers the camera motion; the sliding card is found moving.

    Over a nearly planar scene, small translations and rotations trade off (they move the image
    alike), so the motion is checked by what it does to the static points: their reprojection.
    """
    scene = make_scene(frames=4, card_speed=0.012, shake=0.005, seed=3)
    fwd, bwd = video_flows(scene.rgb, progress=False)
    pfs = [PairFlow(t, t + 1, fwd[t], fb_consistent(fwd[t], bwd[t], 1.0)) for t in range(3)]
    labels = {1: "table", 2: "card"}
    chained, _ = initial_poses(scene.depth, K, pfs, scene.instance, labels, (), 1.0, 1.0)
    W = keyframe_poses(scene.depth, K, scene.rgb, scene.instance, labels, (), 1.0)
    moving = moving_tracks(scene.depth, K, W, pfs, scene.instance, labels, (), 0.5)
    G = relative_poses(scene)
    ground = scene.instance[0] == 1
    X = backproject(scene.depth[0], K)[ground]

    def landing(T):
        Ti = np.linalg.inv(T)
        return project(X @ Ti[:3, :3].T + Ti[:3, 3], K)

    for t in range(1, 4):
        moved = np.linalg.norm(landing(G[t]) - project(X, K), axis=1).mean()
        err = np.linalg.norm(landing(W[t]) - landing(G[t]), axis=1).mean()
        assert err < 0.25 * moved and err < 0.5
        # registering to a keyframe does not accumulate the chain's drift
        assert err <= np.linalg.norm(landing(chained[t]) - landing(G[t]), axis=1).mean() + 0.05
    assert all(2 in m and 1 not in m for m in moving)


def test_full_method_on_a_video_with_drift_and_a_moving_object():
    scene = make_scene(frames=6, card_speed=0.012, shake=0.005, seed=4)
    raw = (scene.depth * np.exp(DRIFT)[:, None, None]).astype(np.float32)
    fwd, bwd = video_flows(scene.rgb, progress=False)
    cfg = DepthConfig(gaps=(1, 2, 4), iterations=150, points_per_pair=400, field_cells=1)
    out = consistent_depth(raw, K, scene.rgb, fwd, bwd, scene.instance, {1: "table", 2: "card"}, cfg, progress=False)
    before, after = frame_log_scale(raw, scene.depth), frame_log_scale(out.depth, scene.depth)
    assert after.std() < 0.25 * before.std()
    assert all(2 in m for m in out.moving)
    # the moving card is not forced static: its depth follows its own frame's correction, no worse than raw
    card = scene.instance == 2
    rel = lambda d: np.abs(d[card] - scene.depth[card]) / scene.depth[card]
    assert np.median(rel(out.depth)) < np.median(rel(raw))
