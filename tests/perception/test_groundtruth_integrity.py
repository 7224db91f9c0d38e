"""The corpus ground truth as perception reads it: damage is an error naming the file, never zeros;
nodes.parquet is read through the nodes table contract."""
import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq
import pytest

from psag.perception.errors import PerceptionError
from psag.perception.groundtruth import read_ground_truth

from tests.perception.scene import make_scene, write_corpus_video


@pytest.fixture
def video(tmp_path):
    scene = make_scene(frames=3)
    return write_corpus_video(scene, tmp_path / "slide"), scene


def test_reads_back_what_was_written(video):
    video_dir, scene = video
    gt = read_ground_truth(video_dir, "slide")
    np.testing.assert_array_equal(gt.depth, scene.depth)
    np.testing.assert_allclose(gt.poses["card"][:, :3, 3], scene.card_pos)


def test_deleted_depth_chunk_is_an_error_not_zeros(video):
    video_dir, _ = video
    (video_dir / "gt.zarr" / "depth" / "c" / "1" / "0" / "0").unlink()
    with pytest.raises(PerceptionError, match=r"'depth': chunk c/1/0/0 \(frame 1\) is missing") as err:
        read_ground_truth(video_dir, "slide")
    assert str(video_dir / "gt.zarr") in str(err.value) and "'slide'" in str(err.value)


def test_nodes_outside_the_contract_are_refused(video):
    video_dir, _ = video
    pq.write_table(pa.table({"frame": pa.array([0], pa.int32()), "node": ["card"]}), video_dir / "nodes.parquet")
    with pytest.raises(PerceptionError, match="nodes") as err:
        read_ground_truth(video_dir, "slide")
    assert str(video_dir / "nodes.parquet") in str(err.value)
