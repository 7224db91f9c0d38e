"""Ground-truth flow and the metrics, against the analytic scene's exact geometry."""
import numpy as np
import pytest

from psag.perception import metrics
from psag.perception.evaluate import gt_flows, static_mask
from psag.perception.geometry import backproject, project
from psag.perception.groundtruth import read_ground_truth
from tests.perception.scene import K, make_scene, write_corpus_video


@pytest.fixture(scope="module")
def gt_scene(tmp_path_factory):
    scene = make_scene(frames=3, card_speed=0.01, shake=0.005, seed=5)
    d = write_corpus_video(scene, tmp_path_factory.mktemp("corpus") / "slide")
    return scene, read_ground_truth(d)


def test_ground_truth_flow_follows_the_camera_and_the_moving_card(gt_scene):
    scene, gt = gt_scene
    assert gt.static_ids() == {0, 1}
    flow = gt_flow0 = gt_flows(gt)[0]
    X = backproject(scene.depth[0], K)
    Xw = X @ scene.world_from_camera[0][:3, :3].T + scene.world_from_camera[0][:3, 3]
    card = scene.instance[0] == 2
    Xw[card] += scene.card_pos[1] - scene.card_pos[0]                # the card slides
    Wi = np.linalg.inv(scene.world_from_camera[1])
    expected = project(Xw @ Wi[:3, :3].T + Wi[:3, 3], K) - project(X, K)
    assert np.abs(gt_flow0 - expected).max() < 1e-3
    assert np.linalg.norm(flow[card], axis=-1).mean() > 1.0          # the card visibly moves


def test_metrics_on_exact_and_drifting_depth(gt_scene):
    scene, gt = gt_scene
    flows, static = gt_flows(gt), static_mask(gt)
    assert metrics.abs_rel(gt.depth, gt.depth) == 0.0 and metrics.delta1(gt.depth, gt.depth) == 1.0
    assert metrics.abs_rel(1.1 * gt.depth, gt.depth) == pytest.approx(0.1, rel=1e-5)
    assert metrics.delta1(1.3 * gt.depth, gt.depth) == 0.0
    tc_true = metrics.temporal_consistency(gt.depth, gt.depth, gt.world_from_camera, flows, static, gt.K)
    assert tc_true < 2e-3                                            # interpolation only
    drift = gt.depth * np.array([1.0, 1.05, 0.97])[:, None, None]
    tc_drift = metrics.temporal_consistency(drift, gt.depth, gt.world_from_camera, flows, static, gt.K)
    assert tc_drift == pytest.approx(0.065, abs=0.01)                # |1.0 - 1.05| then |1.05 - 0.97| x ~z ratio
    assert metrics.epe(flows, flows) == 0.0


def test_instance_matching_is_one_to_one():
    gt = np.zeros((2, 10, 10), np.uint16)
    gt[:, :5] = 1
    gt[:, 5:] = 2
    pred = np.zeros_like(gt)
    pred[:, :5, :8] = 7          # overlaps both, mostly 1
    pred[:, 5:, 2:] = 9
    m = metrics.match_instances(pred, gt, [1, 2])
    assert m[1] == (7, pytest.approx(40 / 50)) and m[2] == (9, pytest.approx(40 / 50))
