"""DIS flow against a known image motion; the tracker recovers identities the detections lack."""
import numpy as np

from psag.perception.backends.base import Detection
from psag.perception.config import TrackerConfig
from psag.perception.flow import DisFlow, fb_consistent, video_flows, warp
from psag.perception.metrics import epe
from psag.perception.tracker import track


def textured(H=72, W=96, dx=0.0, dy=0.0):
    v, u = np.mgrid[0:H, 0:W].astype(float)
    u, v = u - dx, v - dy
    g = 128 + 50 * np.sin(u / 3.1) * np.cos(v / 2.7) + 30 * np.sin((u + 2 * v) / 5.3)
    return np.repeat(np.clip(g, 0, 255).astype(np.uint8)[..., None], 3, -1)


def test_dis_recovers_a_known_translation_and_its_inverse():
    a, b = textured(), textured(dx=2.0, dy=-1.0)
    f = DisFlow("medium")(a, b)
    inner = (slice(8, -8), slice(8, -8))
    truth = np.broadcast_to([2.0, -1.0], f.shape)
    assert epe(f[inner], truth[inner]) < 0.2
    back = DisFlow("medium")(b, a)
    assert fb_consistent(f, back, 1.0)[inner].mean() > 0.95
    # warping b by the flow gives a back
    assert np.abs(warp(b[..., 0].astype(np.float32), f)[inner] - a[..., 0][inner]).mean() < 4.0


def square(H, W, x, y, r=6):
    m = np.zeros((H, W), bool)
    m[max(0, y - r):y + r, max(0, x - r):x + r] = True
    return m


def test_tracker_keeps_identities_through_misses_and_drops_spurious():
    H, W, T = 48, 64, 8
    rng = np.random.default_rng(0)
    # two objects of the same label crossing side by side, ground truth ids 1 (left) and 2 (right)
    paths = {1: [(14 + 2 * t, 24) for t in range(T)], 2: [(48 - 2 * t, 12) for t in range(T)]}
    frames = [textured(H, W)] * T
    _, bwd = video_flows(frames, progress=False)       # a static texture: zero flow
    fwd = -bwd
    dets, truth = [], []
    for t in range(T):
        ds = [(k, Detection("cube", 0.9, square(H, W, *paths[k][t]))) for k in (1, 2)]
        if t == 3:
            ds = ds[1:]                                      # object 1 missed in frame 3
        if t == 5:
            ds.append((0, Detection("cube", 0.6, square(H, W, 58, 40, 3))))   # a one-frame false positive
        order = rng.permutation(len(ds))
        dets.append([ds[i][1] for i in order])
        truth.append([ds[i][0] for i in order])
    res = track(dets, fwd, bwd, TrackerConfig(min_iou=0.3, max_missed=2, min_length=3), (H, W))
    assert len(res.labels) == 2
    # each ground-truth object maps to exactly one track over all frames
    mapping = {}
    for t in range(T):
        for j, k in enumerate(truth[t]):
            if k:
                mapping.setdefault(k, set()).add(res.assignment[t][j])
            else:
                assert res.assignment[t][j] is None           # the spurious blob joins no track
    assert all(len(v) == 1 for v in mapping.values()) and mapping[1] != mapping[2]
    # the missed frame is filled by the track's carried mask
    (tid,) = mapping[1]
    assert (res.instance[3] == tid).sum() > 0
    rows = [r for r in res.rows if r["frame"] == 3 and r["track"] == tid]
    assert rows and rows[0]["source"] == "carried"
