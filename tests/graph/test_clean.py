"""Robust perceived clouds: points bleeding across a depth edge or a mask border are dropped."""
import numpy as np

from psag.graph.clean import depth_edges, interior, main_clusters, reliable_pixels
from psag.graph.points import clouds_of_frame


def _object_on_background():
    """A 20x20 px square at 0.5 m on a background at 1.0 m; the estimate blurs one pixel ring across the edge
    (0.75 m), and the perceived mask is one pixel too large all round (it takes the blurred ring)."""
    depth = np.full((48, 64), 1.0)
    depth[14:34, 22:42] = 0.5
    ring = np.zeros((48, 64), bool)
    ring[13:35, 21:43] = True
    ring[14:34, 22:42] = False
    depth[ring] = 0.75
    inst = np.zeros((48, 64), np.uint16)
    inst[13:35, 21:43] = 1
    return depth, inst


def test_reliable_pixels_keep_only_the_object_interior():
    depth, inst = _object_on_background()
    ok = reliable_pixels(depth, inst)
    assert np.all(depth[ok & (inst == 1)] == 0.5)                      # nothing of the ring or behind it
    assert (ok & (inst == 1)).sum() >= 16 * 16                         # the interior stays
    assert interior(inst)[24, 30] and not interior(inst)[13, 30]
    flat = depth_edges(np.full((10, 10), 0.6) * (1 + 0.01 * np.random.default_rng(0).standard_normal((10, 10))))
    assert not flat.any()                                              # 1 % noise is not an edge


def test_perceived_object_cloud_loses_its_flying_points():
    depth, inst = _object_on_background()
    K = np.array([[60.0, 0, 32], [0, 60.0, 24], [0, 0, 1]])
    raw = clouds_of_frame(depth, inst, K, np.eye(4), {1: "box"}, voxel=0.002, min_points=5)["box"]
    clean = clouds_of_frame(depth, inst, K, np.eye(4), {1: "box"}, voxel=0.002, min_points=5, denoise=True)["box"]
    assert raw[:, 2].max() > 0.7                                       # the ring is in the raw cloud
    np.testing.assert_allclose(clean[:, 2], 0.5, atol=1e-9)


def test_stray_clusters_go_and_large_parts_stay():
    rng = np.random.default_rng(1)
    blob = lambda c, n: rng.normal(scale=0.003, size=(n, 3)) + c
    main, stray, other_half = blob((0, 0, 0), 300), blob((0.2, 0, 0), 20), blob((0, 0.15, 0), 150)
    kept = main_clusters(np.vstack([main, stray]), eps=0.01)
    assert len(kept) == 300 and np.abs(kept[:, 0]).max() < 0.1
    # an object split in two by an occluder keeps both parts (the second is half the first)
    assert len(main_clusters(np.vstack([main, other_half, stray]), eps=0.01)) == 450


def test_an_object_thinner_than_the_border_keeps_its_mask_s_points():
    """A 2-px stream at 0.5 m before a background at 1.0 m: erosion and the depth edge leave none of
    its pixels reliable, so its cloud is its mask's own points (at 0.5 m); the square keeps its interior."""
    depth, inst = _object_on_background()
    depth[2:12, 50:52] = 0.5
    inst[2:12, 50:52] = 2
    K = np.array([[60.0, 0, 32], [0, 60.0, 24], [0, 0, 1]])
    assert not (reliable_pixels(depth, inst) & (inst == 2)).any()
    clouds = clouds_of_frame(depth, inst, K, np.eye(4), {1: "box", 2: "stream"}, voxel=0.002, min_points=5, denoise=True)
    np.testing.assert_allclose(clouds["stream"][:, 2], 0.5, atol=1e-9)
    assert len(clouds["stream"]) >= 5
    np.testing.assert_allclose(clouds["box"][:, 2], 0.5, atol=1e-9)
