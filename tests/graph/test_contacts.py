"""Contact edges on hand-built point clouds with analytic answers."""
import numpy as np
import pytest

from psag.graph.contacts import frame_contacts, pair_contact, smoothed_region
from tests.graph.scenes import box_points


def test_min_distance_and_closest_points_of_two_boxes():
    a = box_points((0, 0, 0), (0.02, 0.02, 0.02), 0.002)
    b = box_points((0.025, 0, 0), (0.045, 0.02, 0.02), 0.002)      # 5 mm gap along x
    c = pair_contact("a", a, "b", b, threshold=0.006, sigma=0.003, cutoff=0.2, spacing=0.002)
    assert c.min_distance == pytest.approx(0.005, abs=1e-9)
    assert c.contact
    assert c.closest_src[0] == pytest.approx(0.02) and c.closest_dst[0] == pytest.approx(0.025)
    # the region lies on b's face towards a, the normal points from b towards a
    assert np.all(c.region[:, 0] < 0.025 + 0.006)
    assert c.normal[0] == pytest.approx(-1.0, abs=0.05)
    far = pair_contact("a", a, "b", b, threshold=0.004, sigma=0.003, cutoff=0.2, spacing=0.002)
    assert not far.contact and len(far.region) == 0


def test_smoothed_region_peaks_at_the_contact_and_decays_as_the_gaussian():
    dst = np.stack([np.arange(0, 0.05, 0.001), np.zeros(50), np.zeros(50)], axis=1)
    src = np.array([[0.0, 0.0, 0.001]])                              # touches dst's first point only
    sigma = 0.004
    w = smoothed_region(dst, src, threshold=0.0015, sigma=sigma, cutoff=0.2)
    # seeds: dst points within 1.5 mm of src -> x = 0 and x = 0.001; weights = sum of two Gaussians
    x = dst[:, 0]
    expect = np.exp(-x ** 2 / (2 * sigma ** 2)) + np.exp(-(x - 0.001) ** 2 / (2 * sigma ** 2))
    expect[x > 3 * sigma + 0.001] = 0.0
    inside = x <= 3 * sigma
    np.testing.assert_allclose(w[inside], (expect / expect.max())[inside], atol=1e-9)


def test_frame_contacts_lists_only_near_pairs():
    a = box_points((0, 0, 0), (0.02, 0.02, 0.02))
    b = box_points((0.022, 0, 0), (0.04, 0.02, 0.02))
    far = box_points((0.5, 0.5, 0.5), (0.52, 0.52, 0.52))
    cs = frame_contacts({"a": a, "b": b, "far": far}, threshold=0.003, sigma=0.003, cutoff=0.2, spacing=0.004)
    assert [(c.src, c.dst, c.contact) for c in cs] == [("a", "b", True)]
    assert cs[0].min_distance == pytest.approx(0.002, abs=1e-9)


def test_the_contact_threshold_scales_with_the_pixel_footprint():
    from psag.graph.contacts import pixel_footprint
    camera = np.zeros(3)
    a = box_points((-0.02, -0.01, 0.49), (0.0, 0.01, 0.51), 0.002)
    b = box_points((0.012, -0.01, 0.49), (0.032, 0.01, 0.51), 0.002)     # 12 mm apart, half a metre away
    # 160 px across a 58 deg field: fx = 80 / tan(29 deg) = 144 px, a pixel is 0.5 m / 144 = 3.5 mm
    fx = 80 / np.tan(np.radians(29))
    fp = {n: pixel_footprint(p, camera, fx) for n, p in (("a", a), ("b", b))}
    assert fp["a"] == pytest.approx(0.5 / fx, rel=0.01)
    kw = dict(threshold=0.006, sigma=0.003, cutoff=0.2, spacing=0.002)
    assert not any(c.contact for c in frame_contacts({"a": a, "b": b}, **kw))
    # 3.5 px of 3.5 mm: the clouds of a coarse image touch at 12 mm; a sharp image's pixel keeps the 6 mm
    assert [c.contact for c in frame_contacts({"a": a, "b": b}, footprint=fp, threshold_px=3.5, **kw)] == [True]
    sharp = {n: f / 4 for n, f in fp.items()}
    assert not any(c.contact for c in frame_contacts({"a": a, "b": b}, footprint=sharp, threshold_px=3.5, **kw))
