"""Both perception sources: the depth stage's layout with the true depth gives the ground-truth clouds."""
import numpy as np
import pytest

from psag.contracts import atomic_zarr, intrinsics, write_frames
from psag.graph.errors import GraphError
from psag.corpus.reader import CorpusVideo
from psag.depth.reader import DepthStore
from psag.graph.points import load_observation, track_names
from psag.perception.reader import PerceptStore


def _load(corpus, source, **kw):
    """The observation through the readers of the three stages' outputs (data/<stage>/v)."""
    data = corpus.parent.parent
    return load_observation(CorpusVideo(corpus), source, 0.002, 5, DepthStore(data / "depth" / "v"),
                            PerceptStore(data / "perceive" / "v"), **kw)


def _scene(tmp_path):
    rng = np.random.default_rng(0)
    n, h, w = 3, 24, 32
    depth = (0.5 + 0.05 * rng.random((n, h, w))).astype(np.float32)
    inst = np.zeros((n, h, w), np.uint16)
    inst[:, 2:12, 3:15], inst[:, 14:22, 16:30] = 1, 2
    K = np.array([[40.0, 0, 16], [0, 40.0, 12], [0, 0, 1]], np.float32)
    W = np.tile(np.eye(4, dtype=np.float32), (n, 1, 1))
    W[:, :3, 3] = [[0, 0, 0], [0.01, 0, 0], [0.02, 0, 0]]
    intr = intrinsics(40.0, 40.0, 16, 12, w, h)
    corpus = tmp_path / "data" / "corpus" / "v"
    with atomic_zarr(corpus / "gt.zarr", {"labels": {"0": "room", "1": "knife", "2": "right_hand"},
                                           "times_s": [0.0, 0.1, 0.2], "fps": 10.0}) as g:
        write_frames(g, "depth", depth, ("frame", "y", "x"), "m", intrinsics=intr)
        write_frames(g, "instance", inst, ("frame", "y", "x"), "1", intrinsics=intr)
        write_frames(g, "intrinsics", np.tile(K, (n, 1, 1)), ("frame", "row", "col"), "px")
        write_frames(g, "world_from_camera", W, ("frame", "row", "col"), "m")
    with atomic_zarr(tmp_path / "data" / "depth" / "v" / "depth.zarr", {"intrinsics": intr}) as g:
        write_frames(g, "depth", depth, ("frame", "y", "x"), "m", intrinsics=intr)
        write_frames(g, "world_from_camera", W, ("frame", "row", "col"), "m")
    with atomic_zarr(tmp_path / "data" / "perceive" / "v" / "percept.zarr", {"tracks": {"1": "knife", "2": "hand"}}) as g:
        write_frames(g, "instance", inst, ("frame", "y", "x"), "1")
    return corpus


def test_depth_source_with_true_depth_matches_the_ground_truth_source(tmp_path):
    corpus = _scene(tmp_path)
    a = _load(corpus, "gt")
    b = _load(corpus, "depth", denoise=False)
    assert set(b.names.values()) == {"knife", "hand"}
    for t in range(3):
        np.testing.assert_allclose(b.clouds[t]["knife"], a.clouds[t]["knife"], atol=1e-6)
        np.testing.assert_allclose(b.clouds[t]["hand"], a.clouds[t]["right_hand"], atol=1e-6)


def test_missing_depth_output_is_an_error_naming_the_stage(tmp_path):
    corpus = _scene(tmp_path)
    import shutil
    shutil.rmtree(tmp_path / "data" / "depth")
    with pytest.raises(GraphError, match=r"'v'.*depth.zarr is missing; run `psag run depth`"):
        _load(corpus, "depth")


def test_tracks_sharing_a_label_get_distinct_names():
    assert track_names({1: "hand", 2: "knife", 3: "hand"}) == {1: "hand_1", 2: "knife", 3: "hand_3"}


def test_depth_source_denoising_drops_flying_points(tmp_path):
    import zarr

    corpus = _scene(tmp_path)
    clean = _load(corpus, "depth", denoise=False)
    # estimated depth bleeding across an edge: three pixels of the knife land 0.5 m behind it
    arr = zarr.open_array(str(tmp_path / "data" / "depth" / "v" / "depth.zarr" / "depth"), mode="r+")
    frame = np.asarray(arr[0])
    frame[2, 3:6] += 0.5
    arr[0] = frame
    noisy = _load(corpus, "depth", denoise=False)
    cleaned = _load(corpus, "depth")
    name = next(k for k in clean.clouds[0] if "knife" in k)
    far = lambda pts: int((pts[:, 2] > clean.clouds[0][name][:, 2].max() + 0.2).sum())
    assert far(noisy.clouds[0][name]) == 3 and far(cleaned.clouds[0][name]) == 0


def test_depth_source_with_a_table_track_is_anchored_on_the_table(tmp_path):
    from tests.graph.test_anchor import K as K_cam, _look_at, _table_depth
    n = 4
    eyes = [(0.0, -0.5, 0.45), (0.05, -0.48, 0.47), (-0.04, -0.52, 0.44), (0.02, -0.5, 0.5)]
    W = np.array([_look_at(e, (0.0, 0.0, 0.0)) for e in eyes])
    depth, table = map(np.array, zip(*(_table_depth(w) for w in W)))
    inst = np.where(table, 5, 0).astype(np.uint16)
    inst[:, 20:28, 28:36] = 3                                        # a "cup" mask on the table
    scale = np.array([1.0, 1.1, 0.9, 1.0])                           # perceived depth: per-frame scale error
    intr = intrinsics(60.0, 60.0, 32, 24, 64, 48)
    corpus = tmp_path / "data" / "corpus" / "v"
    with atomic_zarr(corpus / "gt.zarr", {"labels": {"0": "room", "1": "table"}, "times_s": [0.0, 0.1, 0.2, 0.3]}) as g:
        write_frames(g, "depth", depth.astype(np.float32), ("frame", "y", "x"), "m", intrinsics=intr)
    with atomic_zarr(tmp_path / "data" / "depth" / "v" / "depth.zarr", {"intrinsics": intr}) as g:
        write_frames(g, "depth", (depth * scale[:, None, None]).astype(np.float32), ("frame", "y", "x"), "m", intrinsics=intr)
        write_frames(g, "world_from_camera", (np.linalg.inv(W[0]) @ W).astype(np.float32), ("frame", "row", "col"), "m")
    with atomic_zarr(tmp_path / "data" / "perceive" / "v" / "percept.zarr",
                     {"tracks": {"5": "table", "3": "cup", "4": "hand"}}) as g:
        write_frames(g, "instance", inst, ("frame", "y", "x"), "1")
    obs = _load(corpus, "depth")
    assert obs.anchored
    np.testing.assert_allclose(obs.depth_scale, scale, rtol=1e-4)
    for t in range(n):                                                # the table at z = 0, the cup's pixels too
        assert np.abs(obs.clouds[t]["table"][:, 2]).max() < 2e-4
        assert np.abs(obs.clouds[t]["cup"][:, 2]).max() < 2e-4
    plain = _load(corpus, "depth", support_label=None)
    assert not plain.anchored and plain.depth_scale is None
    assert np.abs(plain.clouds[0]["table"][:, 2]).min() > 0.2          # camera 0's frame: the table lies ahead
