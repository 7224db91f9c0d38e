"""The renderer against analytic geometry: plane depth, projected masks, particle splats, z-test."""
import cv2
import numpy as np
import pytest

from psag.corpus import meshes as M
from psag.corpus.camera import Camera, intrinsics
from psag.corpus.render import Particles, render, rigid_instance
from psag.geometry import look_at, pose_matrix, quat_euler_deg

W, H = 80, 60


def _camera(eye=(0.3, -0.4, 0.5), target=(0.0, 0.0, 0.0)) -> Camera:
    return Camera(intrinsics(W, H, 60.0), W, H, look_at(eye, target))


def test_depth_of_a_tilted_plane_matches_ray_plane_intersection():
    cam = _camera()
    q = quat_euler_deg((20, -10, 30))
    T = pose_matrix((0.01, 0.02, -0.03), q)
    slab = rigid_instance(1, M.box((2.0, 2.0, 0.01), (0, 0, -0.01)), (0.5, 0.5, 0.5), "plain", T)
    frame = render(cam, [slab], None, (0, 0, -1))
    # analytic: the slab's top face is the plane n . X = n . p0 with n its local z axis
    n = T[:3, :3] @ [0, 0, 1.0]
    p0 = T[:3, 3]
    u, v = np.meshgrid(np.arange(W) + 0.5, np.arange(H) + 0.5)
    K = cam.K
    d_cam = np.stack([(u - K[0, 2]) / K[0, 0], (v - K[1, 2]) / K[1, 1], np.ones_like(u)], -1)
    R, o = cam.world_from_camera[:3, :3], cam.world_from_camera[:3, 3]
    d_world = d_cam @ R.T
    t = ((p0 - o) @ n) / (d_world @ n)          # z-depth, since d_cam has unit z
    assert np.all(frame.instance == 1)
    np.testing.assert_allclose(frame.depth, t, atol=2e-5)


def test_mask_of_a_box_matches_its_projected_silhouette():
    cam = _camera()
    half = np.array([0.05, 0.08, 0.04])
    T = pose_matrix((0.02, -0.01, 0.03), quat_euler_deg((10, 25, -40)))
    frame = render(cam, [rigid_instance(7, M.box(half), (0.8, 0.2, 0.2), "plain", T)], None, (0, 0, -1))
    corners = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)]) * half
    world = corners @ T[:3, :3].T + T[:3, 3]
    cw = np.linalg.inv(cam.world_from_camera)
    rvec, _ = cv2.Rodrigues(cw[:3, :3])
    px, _ = cv2.projectPoints(world, rvec, cw[:3, 3], cam.K, None)
    hull = cv2.convexHull(px.reshape(-1, 2).astype(np.float32))
    # rasterize the silhouette at pixel centres (pixel (i, j) covers [i, i+1) x [j, j+1))
    u, v = np.meshgrid(np.arange(W) + 0.5, np.arange(H) + 0.5)
    inside = np.array([cv2.pointPolygonTest(hull, (float(a), float(b)), False) >= 0
                       for a, b in zip(u.ravel(), v.ravel())]).reshape(H, W)
    mask = frame.instance == 7
    iou = (mask & inside).sum() / (mask | inside).sum()
    assert inside.sum() > 200
    assert iou > 0.97
    # where they differ, the pixel centre lies within a pixel of the silhouette's outline
    for b, a in zip(*np.nonzero(mask ^ inside)):
        assert abs(cv2.pointPolygonTest(hull, (a + 0.5, b + 0.5), True)) < 1.0


def test_particle_splat_depth_is_the_front_of_each_sphere_and_wins_the_z_test():
    w, h = 160, 120
    cam = Camera(intrinsics(w, h, 60.0), w, h, look_at((0, 0, 1.0), (0, 0, 0), up=(0, 1, 0)))
    g = np.stack(np.meshgrid(np.linspace(-0.09, 0.09, 7), np.linspace(-0.09, 0.09, 7)), -1).reshape(-1, 2)
    r = 0.01
    pts = np.c_[g, 0.2 + 0.01 * np.arange(len(g)) % 3]
    wall = rigid_instance(1, M.box((1, 1, 0.01), (0, 0, -0.01)), (0.6, 0.6, 0.6), "plain", np.eye(4))
    parts = Particles(pts, np.tile([0.1, 0.9, 0.1], (len(pts), 1)), np.full(len(pts), 5, np.uint16), r)
    frame = render(cam, [wall], parts, (0, 0, -1))
    uv, z = cam.project(pts)
    rp = cam.K[0, 0] * r / z
    # expected: at each pixel centre, the nearest sphere front among the spheres covering it
    u, v = np.meshgrid(np.arange(w) + 0.5, np.arange(h) + 0.5)
    e2 = ((u[..., None] - uv[:, 0]) ** 2 + (v[..., None] - uv[:, 1]) ** 2) / rp ** 2
    front = np.where(e2 < 1, z - r * np.sqrt(np.clip(1 - e2, 0, 1)), np.inf).min(-1)
    covered = np.isfinite(front)
    assert covered.sum() > 3 * len(pts)
    np.testing.assert_array_equal(frame.instance == 5, covered)
    np.testing.assert_allclose(frame.depth[covered], front[covered], atol=1e-5)
    # elsewhere the wall shows at its own depth (1.0 m from the camera)
    np.testing.assert_allclose(frame.depth[~covered], 1.0, atol=1e-5)
    # a particle behind the wall is hidden
    behind = Particles(np.array([[0.0, 0.0, -0.05]]), np.ones((1, 3)), np.array([9], np.uint16), 0.01)
    assert not (render(cam, [wall], behind, (0, 0, -1)).instance == 9).any()
