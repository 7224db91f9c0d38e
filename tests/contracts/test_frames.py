"""Zarr frame layout: one chunk per frame, dimension names, units and intrinsics, checked on read."""
import numpy as np
import pytest
import zarr

from psag.contracts import (ContractError, atomic_zarr, create_frames, intrinsics, intrinsics_matrix,
                            open_frames, write_frames)

K = intrinsics(fx=300.0, fy=310.0, cx=160.0, cy=120.0, width=320, height=240)


def make_store(path, n=4):
    rng = np.random.default_rng(0)
    depth = rng.uniform(0.3, 2.0, size=(n, 6, 8)).astype(np.float32)
    masks = rng.integers(1, 5, size=(n, 6, 8)).astype(np.uint16)
    with atomic_zarr(path, attributes={"video": "demo"}) as g:
        write_frames(g, "depth", depth, dims=("frame", "y", "x"), units="m", intrinsics=K)
        arr = create_frames(g, "masks", n, (6, 8), np.uint16, ("frame", "y", "x"), units="1")
        for i in range(n):  # streamed frame by frame, as a renderer does
            arr[i] = masks[i]
    return depth, masks


def test_round_trip_with_one_chunk_per_frame(tmp_path):
    path = tmp_path / "gt.zarr"
    depth, masks = make_store(path)
    arr = open_frames(path, "depth", dims=("frame", "y", "x"), dtype=np.float32, units="m")
    np.testing.assert_array_equal(arr[...], depth)
    np.testing.assert_array_equal(open_frames(path, "masks", units="1")[...], masks)
    assert arr.metadata.dimension_names == ("frame", "y", "x")
    np.testing.assert_array_equal(intrinsics_matrix(arr.attrs["intrinsics"]),
                                  [[300, 0, 160], [0, 310, 120], [0, 0, 1]])
    # independent of zarr's API: the store holds exactly one chunk file per frame
    chunk_files = [p for p in (path / "depth").rglob("*") if p.is_file() and p.name != "zarr.json"]
    assert len(chunk_files) == depth.shape[0]
    assert zarr.open_group(str(path), mode="r").attrs["video"] == "demo"


@pytest.mark.parametrize("kwargs, message", [
    (dict(name="flow"), "missing array 'flow'"),
    (dict(name="depth", dims=("frame", "v", "u")), "dimension_names"),
    (dict(name="depth", dtype=np.float16), "dtype float32, expected float16"),
    (dict(name="depth", units="mm"), "units 'm', expected 'mm'"),
])
def test_read_checks_name_the_array(tmp_path, kwargs, message):
    path = tmp_path / "gt.zarr"
    make_store(path)
    with pytest.raises(ContractError, match=message) as err:
        open_frames(path, **kwargs)
    assert str(path) in str(err.value)


def test_foreign_arrays_are_refused(tmp_path):
    path = tmp_path / "raw.zarr"
    g = zarr.open_group(str(path), mode="w", zarr_format=3)
    g.create_array("nounits", shape=(2, 3), chunks=(1, 3), dtype="float32", dimension_names=("frame", "x"))
    g.create_array("bigchunks", shape=(4, 3), chunks=(4, 3), dtype="float32",
                   dimension_names=("frame", "x"), attributes={"units": "m"})
    g.create_array("nodims", shape=(2, 3), chunks=(1, 3), dtype="float32", attributes={"units": "m"})
    with pytest.raises(ContractError, match="'nounits': attribute 'units' missing"):
        open_frames(path, "nounits")
    with pytest.raises(ContractError, match="'bigchunks': chunks"):
        open_frames(path, "bigchunks")
    with pytest.raises(ContractError, match="'nodims': dimension_names"):
        open_frames(path, "nodims")
    with pytest.raises(ContractError, match="not a Zarr group"):
        open_frames(tmp_path / "nothing.zarr", "depth")


def test_writer_refuses_bad_layouts(tmp_path):
    g = zarr.open_group(str(tmp_path / "s.zarr"), mode="w", zarr_format=3)
    with pytest.raises(ContractError, match="dtype float64"):
        write_frames(g, "d", np.zeros((2, 3)), dims=("frame", "x"), units="m")
    with pytest.raises(ContractError, match="must start with 'frame'"):
        write_frames(g, "d", np.zeros((2, 3), np.float32), dims=("x", "frame"), units="m")
    with pytest.raises(ContractError, match="units must be given"):
        write_frames(g, "d", np.zeros((2, 3), np.float32), dims=("frame", "x"), units="")
    with pytest.raises(ContractError, match="intrinsics"):
        write_frames(g, "d", np.zeros((2, 3), np.float32), dims=("frame", "x"), units="m",
                     intrinsics={"fx": 1.0})


def test_failed_store_write_keeps_the_previous_store(tmp_path):
    path = tmp_path / "gt.zarr"
    depth, _ = make_store(path)
    with pytest.raises(RuntimeError):
        with atomic_zarr(path) as g:
            write_frames(g, "depth", np.zeros_like(depth), dims=("frame", "y", "x"), units="m")
            raise RuntimeError("simulation diverged")
    np.testing.assert_array_equal(open_frames(path, "depth")[...], depth)
