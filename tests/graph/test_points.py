"""Back-projection of depth with intrinsics and camera pose (analytic plane)."""
import numpy as np

from psag.graph.points import backproject, clouds_of_frame


def test_a_fronto_parallel_depth_image_lands_on_its_world_plane():
    K = np.array([[100.0, 0, 32], [0, 100.0, 24], [0, 0, 1]])
    T = np.eye(4)
    T[:3, :3] = np.array([[1, 0, 0], [0, -1, 0], [0, 0, -1]])    # camera looking down -z from z = 1
    T[:3, 3] = [0.2, 0.1, 1.0]
    depth = np.full((48, 64), 0.8)
    P = backproject(depth, K, T)
    np.testing.assert_allclose(P[..., 2], 0.2, atol=1e-12)            # 0.8 m below the camera
    # pixel centre (32.5, 24.5) is 0.5 px right/down of the principal point: x + 0.004, y - 0.004
    np.testing.assert_allclose(P[24, 32, :2], [0.2 + 0.5 / 100 * 0.8, 0.1 - 0.5 / 100 * 0.8], atol=1e-12)
    inst = np.zeros((48, 64), np.uint16)
    inst[:10, :10] = 3
    clouds = clouds_of_frame(depth, inst, K, T, {3: "cup", 4: "absent"}, voxel=0.001, min_points=5)
    assert set(clouds) == {"cup"} and len(clouds["cup"]) == 100
