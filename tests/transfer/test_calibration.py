"""Calibration recovers the known camera poses from rendered AprilTag boards."""
import dataclasses

import numpy as np

from psag.corpus.cell import CellConfig, render_cell, ring_cameras
from psag.corpus.scene import load_spec
from psag.transfer.calibration import calibrate, pose_error


def test_calibration_recovers_camera_poses_from_a_rendered_board():
    cfg = CellConfig(cameras=3, seed=4)
    r = render_cell(load_spec("test/rolling_dough_stiff"), cfg, seed=0)
    truth = np.asarray(r.truth["world_from_camera"])
    poses, problems = calibrate(list(r.rgb), r.K, cfg.board, np.asarray(r.truth["world_from_board"]))
    assert problems == [] and sorted(poses) == [0, 1, 2]
    for c, p in poses.items():
        mm, deg = pose_error(p.world_from_camera, truth[c])
        assert mm < 3.0 and deg < 0.3, (c, mm, deg)
        assert p.rms_px < 0.5
    # the estimate is the board's measurement, not the nominal ring pose it was mounted near
    nominal = ring_cameras(dataclasses.replace(cfg, jitter_m=0.0, jitter_deg=0.0))
    assert any(pose_error(n.world_from_camera, p.world_from_camera)[0] > 3.0 for n, p in zip(nominal, poses.values()))
