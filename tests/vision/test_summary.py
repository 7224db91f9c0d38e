"""The vision stage's metrics hold results only: its timings stay in the run's facts."""
import json

from psag.stage import ItemResult
from psag.vision.stage import summary


def test_vision_metrics_hold_no_timings(tmp_path):
    (tmp_path / "summary.json").write_text(json.dumps({"heldout_depth_absrel": 0.18, "heldout_mask_iou": 0.2}))
    facts = {"render_seconds": 237.3, "train_seconds": 600.1, "render_cpu_seconds": 171.2,
             "train_cpu_seconds": 512.8, "threads": 1, "seconds": 868.7}
    out = summary(None, None, {"models": ItemResult({"summary": tmp_path / "summary.json"}, facts)})
    assert out == {"heldout_depth_absrel": 0.18, "heldout_mask_iou": 0.2, "threads": 1}
