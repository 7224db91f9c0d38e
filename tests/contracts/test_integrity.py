"""Corrupt or missing data is caught and named: per-chunk checksums in every Zarr store, and every
read or write error names its file (damaged JSON, Parquet, Zarr metadata; a write the OS refuses)."""
import json
import subprocess
import sys

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq
import pytest
import zarr

from psag.contracts import (NODES, ContractError, atomic_zarr, read_attrs, read_frames, read_json, write_frames)

FRAMES = np.arange(4 * 6 * 8, dtype=np.float32).reshape(4, 6, 8) / 7.0


def make_store(path):
    frames = FRAMES.copy()
    frames[2] = 0.0  # equal to the fill value: still stored, so its absence means damage
    with atomic_zarr(path, {"video": "demo"}) as g:
        write_frames(g, "depth", frames, ("frame", "y", "x"), "m")
    return frames


def test_every_chunk_is_stored_and_checksummed(tmp_path):
    path = tmp_path / "gt.zarr"
    frames = make_store(path)
    meta = json.loads((path / "depth" / "zarr.json").read_text())
    assert [c["name"] for c in meta["codecs"]][-1] == "crc32c"
    assert sorted(p.name for p in (path / "depth" / "c").iterdir()) == ["0", "1", "2", "3"]
    np.testing.assert_array_equal(read_frames(path, "depth"), frames)


def test_deleted_chunk_is_an_error_naming_file_array_and_chunk(tmp_path):
    path = tmp_path / "gt.zarr"
    make_store(path)
    (path / "depth" / "c" / "1" / "0" / "0").unlink()
    with pytest.raises(ContractError) as err:
        read_frames(path, "depth")
    assert str(path) in str(err.value) and "'depth'" in str(err.value) and "c/1/0/0 (frame 1) is missing" in str(err.value)


@pytest.mark.parametrize("where", [0.5, 0.9])  # inside the compressed data, near its end
def test_flipped_byte_is_an_error_naming_the_chunk(tmp_path, where):
    path = tmp_path / "gt.zarr"
    make_store(path)
    chunk = path / "depth" / "c" / "3" / "0" / "0"
    data = bytearray(chunk.read_bytes())
    data[int(len(data) * where)] ^= 0x01
    chunk.write_bytes(bytes(data))
    with pytest.raises(ContractError, match=r"chunk c/3/0/0 \(frame 3\) is damaged") as err:
        read_frames(path, "depth")
    assert str(path) in str(err.value)


def test_store_without_checksums_is_refused(tmp_path):
    path = tmp_path / "old.zarr"
    g = zarr.open_group(str(path), mode="w", zarr_format=3)
    g.create_array("depth", shape=(2, 3), chunks=(1, 3), dtype="float32", dimension_names=("frame", "x"),
                   attributes={"units": "m"})
    with pytest.raises(ContractError, match="no crc32c checksum"):
        read_frames(path, "depth")


def test_damaged_zarr_metadata_and_json_name_the_file(tmp_path):
    path = tmp_path / "gt.zarr"
    make_store(path)
    (path / "zarr.json").write_text('{"zarr_format": 3, "node_type": "gr')
    with pytest.raises(ContractError, match="unreadable Zarr metadata") as err:
        read_attrs(path)
    assert str(path) in str(err.value)
    meta = tmp_path / "meta.json"
    meta.write_text('{"fps": 10,')
    with pytest.raises(ContractError, match="not valid JSON") as err:
        read_json(meta)
    assert str(meta) in str(err.value)


def test_damaged_parquet_page_names_the_file(tmp_path):
    path = tmp_path / "nodes.parquet"
    rows = [dict(frame=t, time=t / 10, node="cup", label="cup", role="object", pos_world=[0.0, 0.0, 0.1 * t],
                 quat_world=[1.0, 0.0, 0.0, 0.0], scale=[0.1, 0.1, 0.1]) for t in range(200)]
    NODES.write(rows, path)
    data = bytearray(path.read_bytes())
    for i in range(200, 1200):  # data pages sit after the 4-byte magic, before the footer
        data[i] ^= 0xFF
    path.write_bytes(bytes(data))
    with pytest.raises(ContractError) as err:
        NODES.read(path)
    assert str(path) in str(err.value)


def test_write_refused_by_the_os_names_the_file(tmp_path):
    """A real kernel refusal (file size limit: EFBIG, as ENOSPC is for a full disk) inside an atomic write."""
    target = tmp_path / "depth.zarr"
    code = f"""
import resource, signal, sys
import numpy as np
from psag.contracts import atomic_zarr, write_frames, write_json
signal.signal(signal.SIGXFSZ, signal.SIG_IGN)
resource.setrlimit(resource.RLIMIT_FSIZE, (512, 512))
for what in ("json", "zarr"):
    try:
        if what == "json":
            write_json({str(tmp_path / 'metrics.json')!r}, {{"x": list(range(1000))}})
        else:
            with atomic_zarr({str(target)!r}) as g:
                write_frames(g, "depth", np.random.default_rng(0).random((2, 64, 64), np.float32), ("frame", "y", "x"), "m")
    except OSError as exc:
        print(what, exc.errno, exc)
"""
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    lines = dict(line.split(" ", 1) for line in out.stdout.splitlines())
    assert set(lines) == {"json", "zarr"}, out.stderr
    assert lines["json"].startswith("27 ") and str(tmp_path / "metrics.json") in lines["json"]
    assert lines["zarr"].startswith("27 ") and str(target) in lines["zarr"]
    assert not target.exists() and not (tmp_path / "metrics.json").exists()
