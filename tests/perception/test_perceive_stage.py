"""The perceive stage end to end on a small analytic video: contracts of both backends, clear errors."""
import dataclasses
import pathlib

import numpy as np
import pytest
import zarr

from psag.contracts import open_frames
from psag.perception.config import PerceiveConfig
from psag.perception.errors import PerceptionError
from psag.perception.stage import run_video
from psag.perception.backends.models import ModelsBackend
from psag.perception.config import ModelsConfig
from psag.perception.contracts import DETECTIONS, PERCEPT_ARRAYS, TRACKS
from tests.perception.scene import H, K, W, make_scene, write_corpus_video
from tests.perception.tiny_models import write_tiny_weights


@pytest.fixture(scope="module")
def corpus(tmp_path_factory):
    root = tmp_path_factory.mktemp("corpus")
    write_corpus_video(make_scene(frames=6, card_speed=0.01, shake=0.004, seed=7), root / "slide")
    return root


@pytest.fixture(scope="module")
def weights(tmp_path_factory):
    return write_tiny_weights(tmp_path_factory.mktemp("weights"), ["table", "card"])


def contract_of(video_dir: pathlib.Path) -> dict:
    store = video_dir / "percept.zarr"
    out = {}
    for name, (dims, dtype, units) in PERCEPT_ARRAYS.items():
        a = open_frames(store, name, dims, dtype, units)
        out[name] = (a.shape, str(a.dtype), tuple(a.metadata.dimension_names), a.attrs["units"])
    out["tracks"] = TRACKS.read(video_dir / "tracks.parquet").schema
    out["detections"] = DETECTIONS.read(video_dir / "detections.parquet").schema
    out["attrs"] = sorted(zarr.open_group(str(store), mode="r").attrs.keys())
    return out


def test_both_backends_write_identical_contracts(corpus, weights, tmp_path):
    oracle = PerceiveConfig(tracker=dataclasses.replace(PerceiveConfig().tracker, min_length=2))
    models = dataclasses.replace(oracle, backend="models", models=ModelsConfig(weights_dir=str(weights)))
    paths = {}
    for cfg in (oracle, models):
        out = tmp_path / cfg.backend / "slide"
        paths[cfg.backend] = run_video(cfg, "slide", corpus, out, tmp_path / "reports", progress=False)
    a, b = contract_of(tmp_path / "oracle" / "slide"), contract_of(tmp_path / "models" / "slide")
    assert a == b
    assert a["depth_raw"][0] == (6, H, W) and a["flow_fwd"][0] == (5, H, W, 2)
    # the oracle backend passes the truth through its error model: close to it, not equal
    import json
    m = json.loads(pathlib.Path(paths["oracle"]["metrics"]).read_text())
    assert 0.01 < m["depth_abs_rel"] < 0.25 and m["mask_iou"] > 0.5 and m["flow_epe_px"] < 1.0
    # points are the depth back-projected with the intrinsics
    g = zarr.open_group(str(tmp_path / "oracle" / "slide" / "percept.zarr"), mode="r")
    assert np.allclose(g["points"][2][..., 2], g["depth_raw"][2])
    assert pathlib.Path(paths["models"]["figure"]).is_file()


def test_missing_weights_folder_is_named(tmp_path):
    cfg = PerceiveConfig(backend="models", models=ModelsConfig(weights_dir=str(tmp_path / "nowhere")))
    with pytest.raises(PerceptionError, match=r"no zoedepth weights at .*nowhere/zoedepth"):
        ModelsBackend(cfg)


def test_corrupt_empty_and_unanswered_videos_get_clear_errors(corpus, tmp_path):
    import shutil
    for name, damage in (("garbled", lambda p: p.write_bytes(b"\x00not an mp4" * 50)),
                         ("empty", lambda p: p.write_bytes(b""))):
        shutil.copytree(corpus / "slide", tmp_path / name)
        damage(tmp_path / name / "video.mp4")
    with pytest.raises(PerceptionError, match=r"video 'garbled': .*video.mp4: not a video"):
        run_video(PerceiveConfig(), "garbled", tmp_path, tmp_path / "out" / "garbled", progress=False)
    with pytest.raises(PerceptionError, match=r"video 'empty': .*video.mp4: the file is empty"):
        run_video(PerceiveConfig(), "empty", tmp_path, tmp_path / "out" / "empty", progress=False)
    with pytest.raises(PerceptionError, match=r"video 'slide': the prompt \['avocado'\] finds nothing"):
        run_video(PerceiveConfig(prompts={"slide": "avocado."}), "slide", corpus, tmp_path / "out" / "slide",
                  progress=False)
    assert not (tmp_path / "out" / "slide" / "percept.zarr").exists()     # nothing half-written


def test_a_prompted_hand_that_is_in_no_frame_is_an_error_naming_the_video_file(corpus, tmp_path):
    # the slide scene has a table and a card, no hand; no spurious detections either (their label is random)
    import psag.perception.config as pc
    oracle = PerceiveConfig(prompts={"slide": "table. card. hand."}, oracle=pc.OracleConfig(
        detection_error=dataclasses.replace(pc.DetectionErrorConfig(), spurious_rate=0.0)))
    with pytest.raises(PerceptionError, match=r"video 'slide' \(.*slide/video.mp4\): no hand in any of its 6 frames"):
        run_video(oracle, "slide", corpus, tmp_path / "out" / "slide", progress=False)
    assert not (tmp_path / "out" / "slide" / "percept.zarr").exists()


def test_a_video_without_ground_truth_is_perceived_and_its_evaluation_skipped(corpus, tmp_path, monkeypatch):
    """The perceive stage reads the frames, calibration.yaml and prompt.txt only; with the ground truth
    gone, a perceiving backend (here a replay of the oracle's percepts) still runs, the oracle does not."""
    import shutil
    from psag.perception.backends import BACKENDS
    from psag.perception.backends.oracle import OracleBackend
    from psag.perception.video import read_video
    from tests.corpus import replay

    cfg = PerceiveConfig(tracker=dataclasses.replace(PerceiveConfig().tracker, min_length=2))
    video = read_video(corpus / "slide", "slide")
    replay.RECORDED.update(frames=OracleBackend(cfg).perceive(video, progress=False), K=K, labels=("table", "card"),
                           shape=(6, H, W))
    bare = tmp_path / "corpus" / "slide"
    shutil.copytree(corpus / "slide", bare)
    shutil.rmtree(bare / "gt.zarr")
    (bare / "nodes.parquet").unlink()
    with pytest.raises(PerceptionError, match=r"video 'slide': the oracle backend .* there is none"):
        run_video(cfg, "slide", bare.parent, tmp_path / "oracle" / "slide", progress=False)
    monkeypatch.setitem(BACKENDS, "replay", "tests.corpus.replay:ReplayBackend")
    paths = run_video(dataclasses.replace(cfg, backend="replay"), "slide", bare.parent, tmp_path / "replay" / "slide",
                      tmp_path / "reports", progress=False)
    import json
    m = json.loads(pathlib.Path(paths["metrics"]).read_text())
    assert m == {"backend": "replay", "frames": 6, "evaluation": "skipped: the video has no ground truth"}
    assert contract_of(tmp_path / "replay" / "slide")["depth_raw"][0] == (6, H, W)
