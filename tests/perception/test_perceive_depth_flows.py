"""The perceive and depth flows over a small corpus in which one video is corrupt: the other is
done, the failure names the video, and the metrics cover what was done."""
import json
import shutil
import textwrap

import pytest

from flows.cached import StageFailed
from flows.stage_flow import stage_flow
from psag import stages
from tests.perception.scene import make_scene, write_corpus_video

pytestmark = pytest.mark.usefixtures("prefect_server")


def test_a_corrupt_video_fails_alone_and_the_batch_goes_on(tmp_path):
    root = tmp_path / "work"
    good = write_corpus_video(make_scene(frames=5, card_speed=0.01, shake=0.004, seed=8), root / "data/corpus/good")
    shutil.copytree(good, root / "data/corpus/broken")
    (root / "data/corpus/broken/video.mp4").write_bytes(b"garbage" * 10)
    params = tmp_path / "params.yaml"
    params.write_text(textwrap.dedent("""
        profile: ci
        corpus: {videos: {good: {scene: cutting_avocado}, broken: {scene: cutting_avocado}}}
        perceive: {tracker: {min_length: 2}, report_frames: 2}
        depth: {gaps: [1, 2], iterations: 20, points_per_pair: 200, report_frames: 2}
        profiles: {ci: {}}
    """))
    with pytest.raises(StageFailed) as err:
        stage_flow(stages.get("perceive"))(params_path=str(params), root=str(root))
    assert set(err.value.failed) == {"broken"} and "not a video" in err.value.failed["broken"]
    assert (root / "data/perceive/good/percept.zarr").is_dir()
    metrics = json.loads((root / "reports/metrics/perceive.json").read_text())
    assert set(metrics) == {"oracle"}          # per backend: the default's figures
    metrics = metrics["oracle"]
    assert set(metrics) == {"good", "mean"} and metrics["mean"]["mask_iou"] == metrics["good"]["mask_iou"]
    assert metrics["good"]["backend"] == "oracle" and metrics["good"]["evaluation"].startswith("against")
    with pytest.raises(StageFailed) as err:
        stage_flow(stages.get("depth"))(params_path=str(params), root=str(root))
    assert set(err.value.failed) == {"broken"}
    d = json.loads((root / "reports/metrics/depth.json").read_text())["oracle"]
    assert d["good"]["after"]["temporal_consistency"] < d["good"]["before"]["temporal_consistency"]
    assert (root / "reports/depth/good.png").is_file() and (root / "reports/perceive/good.png").is_file()
    # the good video alone runs clean, from the cache
    outcome = stage_flow(stages.get("perceive"))(params_path=str(params), videos=["good"], root=str(root))
    assert outcome.cached == ["good"] and not outcome.failed
