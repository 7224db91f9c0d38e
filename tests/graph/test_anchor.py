"""Anchoring perceived depth on the table: known per-frame depth scales and the table plane z = 0."""
import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from psag.graph.anchor import anchor_on_table, camera_points
from psag.graph.errors import GraphError

K = np.array([[60.0, 0, 32], [0, 60.0, 24], [0, 0, 1]])


def _look_at(eye, target):
    """world_from_camera (OpenCV: z forward, y down) of a camera at eye looking at target, world z up."""
    z = np.subtract(target, eye) / np.linalg.norm(np.subtract(target, eye))
    x = np.cross(z, [0, 0, 1.0])
    x /= np.linalg.norm(x)
    T = np.eye(4)
    T[:3, :3], T[:3, 3] = np.stack([x, np.cross(z, x), z], axis=1), eye
    return T


def _table_depth(W):
    """z-depth of the plane z = 0 seen by camera W (64x48), and where the ray hits it (mask)."""
    rays = camera_points(np.ones((48, 64)), K) @ W[:3, :3].T           # world directions of z = 1 rays
    lam = -W[2, 3] / rays[..., 2]
    return np.where(lam > 0, lam, 0.0), lam > 0


def test_per_frame_depth_scales_are_recovered_and_the_table_lands_on_z0():
    eyes = [(0.0, -0.5, 0.45), (0.05, -0.48, 0.47), (-0.04, -0.52, 0.44), (0.02, -0.5, 0.5), (0.0, -0.45, 0.46)]
    W = np.array([_look_at(e, (0.0, 0.0, 0.0)) for e in eyes])
    true_scale = np.array([1.0, 1.08, 0.93, 1.0, 1.04])           # median 1: the metric scale is kept
    depth, table = zip(*(_table_depth(w) for w in W))
    depth = np.array(depth) * true_scale[:, None, None]
    # the depth stage's world: camera 0's frame, tilted and shifted from the table's
    est_W = np.linalg.inv(W[0]) @ W
    a = anchor_on_table(depth, np.tile(K, (5, 1, 1)), est_W, np.array(table))
    np.testing.assert_allclose(a.scale, true_scale, rtol=1e-6)
    for t in range(5):
        pts = camera_points(depth[t] / a.scale[t], K)[table[t]]
        world = pts @ a.world_from_camera[t][:3, :3].T + a.world_from_camera[t][:3, 3]
        np.testing.assert_allclose(world[:, 2], 0.0, atol=1e-6)
        assert a.world_from_camera[t][2, 3] == pytest.approx(eyes[t][2], abs=1e-6)    # camera heights
    # camera 0 sits above the anchored origin, and the camera's motion is kept (a rigid change of world)
    np.testing.assert_allclose(a.world_from_camera[0][:2, 3], 0.0, atol=1e-9)
    rel = lambda M: np.linalg.inv(M[0]) @ M[3]
    np.testing.assert_allclose(rel(a.world_from_camera), rel(W), atol=1e-6)


def test_a_video_without_a_visible_table_is_a_clear_error():
    W = np.array([_look_at((0, -0.5, 0.45), (0, 0, 0))] * 4)
    depth = np.full((4, 48, 64), 0.6)
    with pytest.raises(GraphError, match="table plane was found in 0 of 4 frames"):
        anchor_on_table(depth, np.tile(K, (4, 1, 1)), W, np.zeros((4, 48, 64), bool))
