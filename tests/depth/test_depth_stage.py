"""The depth stage on both backends' output: the same depth.zarr contract; with `models` the
network itself is fine-tuned and its losses fall."""
import dataclasses
import json

import numpy as np
import pytest
import zarr

from psag.contracts import open_frames
from psag.depth.config import DepthConfig
from psag.depth.stage import run_video as depth_video
from psag.perception.config import PerceiveConfig
from psag.perception.errors import PerceptionError
from psag.perception.stage import run_video
from psag.perception.config import ModelsConfig
from tests.perception.scene import make_scene, write_corpus_video
from tests.perception.tiny_models import write_tiny_weights

ARRAYS = {"depth": ("frame", "y", "x"), "world_from_camera": ("frame", "row", "col"),
          "points": ("frame", "y", "x", "xyz"), "dynamic": ("frame", "y", "x")}


def contract(store):
    return {n: (a.shape, str(a.dtype), a.attrs["units"]) for n, a in
            ((n, open_frames(store, n, dims)) for n, dims in ARRAYS.items())}


def test_depth_stage_on_both_backends(tmp_path):
    corpus = tmp_path / "corpus"
    write_corpus_video(make_scene(frames=5, card_speed=0.01, shake=0.004, seed=9), corpus / "slide")
    weights = write_tiny_weights(tmp_path / "weights", ["table", "card"])
    oracle = PerceiveConfig(tracker=dataclasses.replace(PerceiveConfig().tracker, min_length=2))
    models = dataclasses.replace(oracle, backend="models", models=ModelsConfig(weights_dir=str(weights)))
    cfg = DepthConfig(gaps=(1, 2), iterations=40, points_per_pair=300, network_iterations=8, network_lr=1e-3)
    stores = {}
    for pc in (oracle, models):
        run_video(pc, "slide", corpus, tmp_path / pc.backend / "perceive" / "slide", progress=False)
        paths = depth_video(cfg, "slide", tmp_path / pc.backend / "perceive", corpus,
                            tmp_path / pc.backend / "depth" / "slide", tmp_path / "reports", progress=False)
        stores[pc.backend] = paths
    assert contract(stores["oracle"]["depth"]) == contract(stores["models"]["depth"])
    g = zarr.open_group(stores["models"]["depth"], mode="r")
    assert g.attrs["method"] == "fine-tuned depth network"
    raw = zarr.open_group(str(tmp_path / "models/perceive/slide/percept.zarr"), mode="r")["depth_raw"][...]
    assert not np.allclose(g["depth"][...], raw)                       # the network's weights moved
    m = json.loads(open(stores["models"]["metrics"]).read())
    assert m["losses"][-1]["total"] < m["losses"][0]["total"]
    s = json.loads(open(stores["oracle"]["metrics"]).read())
    assert s["after"]["temporal_consistency"] < s["before"]["temporal_consistency"]
    # points are the consistent depth lifted into the estimated world frame
    W = g["world_from_camera"][3].astype(float)
    P = g["points"][3].reshape(-1, 3) - W[:3, 3]
    assert np.allclose((P @ W[:3, :3])[:, 2], g["depth"][3].ravel(), atol=1e-4)


def test_depth_stage_names_a_missing_percept(tmp_path):
    with pytest.raises(PerceptionError, match=r"video 'nothing': no percept at .*run the perceive stage first"):
        depth_video(DepthConfig(), "nothing", tmp_path, None, tmp_path / "out", progress=False)
