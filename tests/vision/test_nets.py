"""The networks: output shapes, metric scale from the focal length, a tiny training run that learns,
and the grouping of class pixels into instances by their centre votes."""
import dataclasses

import numpy as np
import pytest
import torch

from psag.corpus.scene import SCENES_DIR, load_spec
from psag.vision import dataset
from psag.vision.config import DatasetConfig, GroupConfig, NetsConfig, TrainConfig, VisionConfig
from psag.vision.infer import Models, Prediction, instances, predict
from psag.vision.nets import CATEGORIES, OFFSET_SCALE, DepthNet, SegNet
from psag.vision.fit import fit, targets

TINY = VisionConfig(dataset=DatasetConfig(scenes=3, val_scenes=1, views=2, width=48, height=36, supersample=1),
                    nets=NetsConfig((4, 8, 16), (4, 8, 16)), train=TrainConfig(epochs=12, batch=3, lr=1e-2))


@pytest.mark.parametrize("hw", [(36, 48), (37, 50)])
def test_forward_shapes(hw):
    x = torch.randn(2, 3, *hw)
    d, s = DepthNet((4, 8, 16), 48), SegNet((4, 8, 16))
    assert d(x).shape == (2, *hw)
    logits, off = s(x)
    assert logits.shape == (2, len(CATEGORIES), *hw) and off.shape == (2, 2, *hw)


def test_metric_depth_scales_with_the_focal_length():
    net = DepthNet((4, 8), width=100)
    log_c = torch.full((1, 4, 4), np.log(0.5))
    # a camera of focal f0 sees the canonical depth; twice the focal length, twice the depth
    assert torch.allclose(net.metric(log_c, 100.0), torch.full((1, 4, 4), 0.5))
    assert torch.allclose(net.metric(log_c, 200.0), torch.full((1, 4, 4), 1.0))


@pytest.fixture(scope="module")
def samples():
    refs = {"cutting_avocado": load_spec(str(SCENES_DIR / "cutting_avocado.yaml"))}
    return dataset.build_set(range(104729, 104729 + TINY.dataset.scenes), TINY.dataset, refs, progress=False)[0]


def test_a_tiny_training_run_lowers_both_losses(samples):
    torch.manual_seed(0)
    _, _, history = fit(TINY, targets(samples, float(TINY.dataset.width)), progress=False)
    assert history[-1]["depth_log_l1"] < 0.75 * history[0]["depth_log_l1"]
    assert history[-1]["seg"] < 0.9 * history[0]["seg"]


def test_targets_point_every_pixel_at_its_instance_centre(samples):
    t = targets(samples[:1], 48.0)
    s = samples[0]
    ys, xs = np.mgrid[0:36, 0:48]
    k = int(np.bincount(s.instance.ravel())[1:].argmax()) + 1
    m = s.instance == k
    votes_x = xs[m] + t["off"][0, 0].numpy()[m] * OFFSET_SCALE
    assert np.allclose(votes_x, xs[m].mean(), atol=1e-4)
    assert np.allclose(t["logz"][0].numpy()[m], np.log(s.depth[m] * 48.0 / s.K[0, 0]), atol=1e-5)


def _two_blobs(same_centre: bool) -> Prediction:
    H, W = 40, 60
    prob = np.zeros((len(CATEGORIES), H, W), np.float32)
    prob[0] = 1.0
    c = CATEGORIES.index("tomato")
    a, b = np.zeros((H, W), bool), np.zeros((H, W), bool)
    a[5:15, 5:20], b[20:35, 30:55] = True, True
    prob[:, a | b] = 0
    prob[c, a | b] = 1.0
    ys, xs = np.mgrid[0:H, 0:W].astype(np.float32)
    off = np.zeros((2, H, W), np.float32)
    for m in (a, b):
        cx, cy = (xs[a | b].mean(), ys[a | b].mean()) if same_centre else (xs[m].mean(), ys[m].mean())
        off[0][m], off[1][m] = cx - xs[m], cy - ys[m]
    return Prediction(np.ones((H, W), np.float32), prob, off), a, b


def test_instances_split_where_the_votes_point_to_separate_centres():
    p, a, b = _two_blobs(same_centre=False)
    got = instances(p, [CATEGORIES.index("tomato")], GroupConfig())
    assert sorted(m.sum() for _, _, m in got) == sorted([a.sum(), b.sum()])
    assert all(np.array_equal(m, a) or np.array_equal(m, b) for _, _, m in got)
    # the same pixels voting for one centre are one instance (an object cut in two by an occluder)
    p, a, b = _two_blobs(same_centre=True)
    got = instances(p, [CATEGORIES.index("tomato")], GroupConfig())
    assert len(got) == 1 and np.array_equal(got[0][2], a | b) and got[0][1] == pytest.approx(1.0)
    # an unprompted category gives nothing
    assert instances(p, [CATEGORIES.index("knife")], GroupConfig()) == []


def test_scattered_votes_of_one_object_stay_one_instance_and_tight_pieces_stay_apart():
    H, W = 60, 80
    c = CATEGORIES.index("table")
    prob = np.zeros((len(CATEGORIES), H, W), np.float32)
    prob[c] = 1.0
    ys, xs = np.mgrid[0:H, 0:W].astype(np.float32)
    noise = np.random.default_rng(0).normal(0, 2.0, (2, H, W)).astype(np.float32)
    # one object whose offsets fall short of its centre (as a network's do where the centre is ambiguous):
    # its votes spread over a flat cloud
    off = 0.6 * np.stack([xs.mean() - xs, ys.mean() - ys]) + noise
    p = Prediction(np.ones((H, W), np.float32), prob, off)
    split = instances(p, [c], dataclasses.replace(GroupConfig(), merge_spread=0.0))
    assert len(split) > 1                          # the scattered cloud has several histogram peaks
    merged = instances(p, [c], GroupConfig())
    assert len(merged) == 1 and merged[0][2].all()
    # two pieces whose votes are as scattered but whose centres are far apart relative to that stay two
    left = xs < W / 2
    cx = np.where(left, xs[left].mean(), xs[~left].mean())
    off = np.stack([cx - xs, ys.mean() - ys]) + noise
    got = instances(Prediction(p.depth, prob, off), [c], GroupConfig())
    assert sorted(m.sum() for _, _, m in got) == [left.sum(), (~left).sum()]
    assert all(np.array_equal(m, left) or np.array_equal(m, ~left) for _, _, m in got)


def test_predict_resizes_to_the_working_width_and_back(samples):
    torch.manual_seed(0)
    m = Models(DepthNet((4, 8), 48).eval(), SegNet((4, 8)).eval(), 48, GroupConfig())
    frame = np.repeat(np.repeat(samples[0].rgb, 2, 0), 2, 1)          # a 96x72 frame
    K = samples[0].K * [[2], [2], [1]]
    big, small = predict(m, [frame], K)[0], predict(m, [samples[0].rgb], samples[0].K)[0]
    assert big.depth.shape == (72, 96) and big.prob.shape == (len(CATEGORIES), 72, 96)
    assert np.allclose(big.prob.sum(0), 1, atol=1e-5)
    # the same scene at twice the size and twice the focal length: the same metric depth
    assert np.median(np.abs(big.depth[::2, ::2] - small.depth) / small.depth) < 0.1


def test_the_vocabulary_is_the_corpus_kinds_and_the_hand():
    from psag.corpus.objects import KINDS
    assert CATEGORIES == ("background", *KINDS, "hand")
