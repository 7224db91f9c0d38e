"""The CVD losses vanish on true depth and poses and grow when either is perturbed (analytic scene)."""
import numpy as np
import torch

from psag.depth.camera import pose_update
from psag.depth.losses import bilinear, correspondence_losses, gather
from psag.perception.geometry import backproject, project
from tests.perception.scene import K, make_scene


def true_correspondences(scene, i, j):
    """Ground pixels of frame i and where the true geometry puts them in frame j (static only)."""
    X = backproject(scene.depth[i], K)
    M = np.linalg.inv(scene.world_from_camera[j]) @ scene.world_from_camera[i]
    y = project(X @ M[:3, :3].T + M[:3, 3], K)
    H, W = scene.depth.shape[1:]
    v, u = np.mgrid[0:H, 0:W]
    inside = (y[..., 0] > 1) & (y[..., 0] < W - 2) & (y[..., 1] > 1) & (y[..., 1] < H - 2)
    # a point whose target lands on the card would be occluded there: keep ground-to-ground only
    yi = np.rint(y).astype(int).clip(0, [W - 1, H - 1])
    sel = inside & (scene.instance[i] == 1) & (scene.instance[j][yi[..., 1], yi[..., 0]] == 1)
    sel &= np.abs(scene.depth[j][yi[..., 1], yi[..., 0]] - (X @ M[:3, :3].T + M[:3, 3])[..., 2]) < 0.01
    return np.stack([u[sel], v[sel]], -1), y[sel], M


def losses(depth, M, x, y, i=0, j=1):
    d = torch.as_tensor(depth, dtype=torch.float64)
    n = len(x)
    xi = torch.as_tensor(x, dtype=torch.float64)
    yi = torch.as_tensor(y, dtype=torch.float64)
    z_i = gather(d, torch.full((n,), i), xi)
    d_j = bilinear(d, torch.full((n,), j), yi)
    Mt = torch.as_tensor(M, dtype=torch.float64).expand(n, 4, 4)
    return correspondence_losses(z_i, d_j, Mt, torch.as_tensor(K), xi, yi, 1.0)


def test_losses_vanish_on_true_depth_and_poses():
    scene = make_scene(frames=2, card_speed=0.0, shake=0.02, seed=1)
    x, y, M = true_correspondences(scene, 0, 1)
    assert len(x) > 1000
    spatial, disparity = losses(scene.depth, M, x, y)
    # only the bilinear sampling of the plane's depth at subpixel targets differs from exact
    assert spatial.abs().max() < 1e-9
    assert disparity.mean() < 2e-3


def test_losses_grow_with_depth_scale_and_pose_errors():
    scene = make_scene(frames=2, card_speed=0.0, shake=0.02, seed=1)
    x, y, M = true_correspondences(scene, 0, 1)
    s0, d0 = (v.mean().item() for v in losses(scene.depth, M, x, y))
    drifted = scene.depth.copy()
    drifted[1] *= 1.05                      # frame 1's depth 5% too far
    _, d1 = (v.mean().item() for v in losses(drifted, M, x, y))
    assert d1 > 10 * d0 and d1 > 0.02       # |1/z - 1/(1.05 z)| ~ 0.048 / z
    scaled = scene.depth.copy()
    scaled[0] *= 1.05                       # frame 0's points lifted 5% too far: they reproject elsewhere
    s2, _ = (v.mean().item() for v in losses(scaled, M, x, y))
    assert s2 > 1e-4
    bumped = (pose_update(torch.tensor([0.0, 0.01, 0.0, 0.005, 0.0, 0.0], dtype=torch.float64)).numpy() @ M)
    s3, d3 = (v.mean().item() for v in losses(scene.depth, bumped, x, y))
    assert s3 > 1e-3 and s3 > 1000 * s0     # 0.01 rad ~ 0.01 in the spatial loss (angle units)
