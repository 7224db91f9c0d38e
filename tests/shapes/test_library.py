"""Shape library and encoder: a near-copy draw is skipped; encoder parts against references."""
import numpy as np
import torch
from scipy.spatial.transform import Rotation

from psag.shapes.encoder import PointNet2Encoder, farthest_point_sample
from psag.shapes.library import CATEGORIES, chamfer, generate, make_shape
from psag.shapes.novelty import SceneObject, is_near_copy
from psag.shapes.train import embed_clouds


def test_a_near_copy_draw_is_skipped_and_every_member_is_far_from_the_object():
    other = make_shape("knife", 7919, 512).points                # what the library's first knife draw would be
    floor = chamfer(other, make_shape("knife", 7919, 400).points)
    ref = [SceneObject("a test scene", "knife", "knife", other, floor)]
    shapes = generate(2, 7919, 512, lambda s: is_near_copy(s, ref, 0.001))
    knives = [s for s in shapes if s.category == "knife"]
    assert [s.seed for s in knives] == [7920, 7921]
    assert all(chamfer(s.points, other) > 1.25 * floor for s in knives)
    assert len(shapes) == 2 * len(CATEGORIES)
    assert [s.seed for s in generate(2, 7919, 512) if s.category == "knife"] == [7919, 7920]   # nothing refused


def test_farthest_point_sampling_matches_a_numpy_reference():
    rng = np.random.default_rng(0)
    x = rng.normal(size=(2, 50, 3))
    got = farthest_point_sample(torch.from_numpy(x), 10).numpy()
    for b in range(2):
        idx, d = [0], np.full(50, np.inf)
        for _ in range(9):
            d = np.minimum(d, ((x[b] - x[b, idx[-1]]) ** 2).sum(1))
            idx.append(int(np.argmax(d)))
        assert got[b].tolist() == idx


def test_embedding_is_invariant_to_a_rigid_motion_of_the_cloud():
    torch.manual_seed(0)
    model = PointNet2Encoder(16, len(CATEGORIES)).eval()
    pts = make_shape("carton", 11, 512).points
    R = Rotation.from_rotvec([0.4, -1.0, 0.7]).as_matrix()
    a = embed_clouds(model, [pts], 128, seed=5)
    b = embed_clouds(model, [pts @ R.T + [1.0, -2.0, 0.5]], 128, seed=5)
    np.testing.assert_allclose(a, b, atol=1e-4)


def test_perceived_noise_moves_points_along_their_viewing_rays_only():
    from psag.shapes.views import perceived_noise
    rng = np.random.default_rng(0)
    pts = make_shape("mug", 11, 512).points
    eye = np.array([0.0, -0.4, 0.5])
    moved = perceived_noise(pts, eye, rng, 0.006, 0.05)
    d, ray = moved - pts, pts - eye
    ray /= np.linalg.norm(ray, axis=1, keepdims=True)
    np.testing.assert_allclose(np.cross(d, ray), 0.0, atol=1e-12)      # range error, never sideways
    assert 0 < np.abs(d @ np.ones(3)).max() and np.abs((d * ray).sum(1)).max() < 0.006 * 3 * 6
    np.testing.assert_array_equal(perceived_noise(pts, eye, rng, 0.0, 0.05), pts)
