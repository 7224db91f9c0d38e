"""Atomic writes: an interrupted writer leaves the old artifact whole and no half-written one."""
import json
import os
import subprocess
import sys
import textwrap

import pytest

from psag.contracts import atomic_path, remove_stale_temps, write_json, write_text


def siblings(path):
    return sorted(p.name for p in path.parent.iterdir())


def test_file_write_replaces_and_leaves_no_temp(tmp_path):
    target = tmp_path / "meta.json"
    write_json(target, {"b": 1, "a": [1, 2]})
    write_json(target, {"b": 2})
    assert json.loads(target.read_text()) == {"b": 2}
    assert target.read_text().endswith("\n")
    assert siblings(target) == ["meta.json"]


def test_error_inside_the_block_keeps_the_old_file(tmp_path):
    target = tmp_path / "video.mp4"
    write_text(target, "old")
    with pytest.raises(RuntimeError):
        with atomic_path(target) as tmp:
            tmp.write_text("half")
            raise RuntimeError("renderer crashed")
    assert target.read_text() == "old" and siblings(target) == ["video.mp4"]


def test_writer_that_creates_nothing_is_an_error(tmp_path):
    with pytest.raises(FileNotFoundError, match="created nothing"):
        with atomic_path(tmp_path / "x.bin"):
            pass
    assert not (tmp_path / "x.bin").exists()


def test_directory_is_swapped_whole(tmp_path):
    target = tmp_path / "gt.zarr"
    with atomic_path(target, directory=True) as tmp:
        (tmp / "old_only").write_text("1")
        (tmp / "shared").write_text("old")
    with atomic_path(target, directory=True) as tmp:
        (tmp / "sub").mkdir()
        (tmp / "sub" / "new").write_text("2")
        (tmp / "shared").write_text("new")
    assert sorted(p.relative_to(target).as_posix() for p in target.rglob("*")) == ["shared", "sub", "sub/new"]
    assert (target / "shared").read_text() == "new"
    assert siblings(target) == ["gt.zarr"]


def test_failed_directory_write_keeps_the_old_directory(tmp_path):
    target = tmp_path / "gt.zarr"
    with atomic_path(target, directory=True) as tmp:
        (tmp / "depth").write_text("old")
    with pytest.raises(ValueError):
        with atomic_path(target, directory=True) as tmp:
            (tmp / "depth").write_text("new")
            raise ValueError("bad frame")
    assert (target / "depth").read_text() == "old" and siblings(target) == ["gt.zarr"]


def test_killed_writer_leaves_old_artifact_and_its_temp_is_cleaned_later(tmp_path):
    target = tmp_path / "gt.zarr"
    with atomic_path(target, directory=True) as tmp:
        (tmp / "depth").write_text("old")
    # a separate process dies (no cleanup, no exception handling) in the middle of a write
    script = textwrap.dedent(f"""
        import os, pathlib
        from psag.contracts import atomic_path
        with atomic_path(pathlib.Path({str(target)!r}), directory=True) as tmp:
            (tmp / "depth").write_text("half")
            os._exit(9)
    """)
    assert subprocess.run([sys.executable, "-c", script]).returncode == 9
    assert (target / "depth").read_text() == "old"
    leftovers = [n for n in siblings(target) if n != "gt.zarr"]
    assert len(leftovers) == 1 and leftovers[0].startswith(".gt.zarr.tmp-")
    # the writer is gone, so its temporary is removed by the next writer of the same artifact
    assert [p.name for p in remove_stale_temps(target)] == leftovers
    assert siblings(target) == ["gt.zarr"]


def test_temp_of_a_live_writer_is_not_removed(tmp_path):
    target = tmp_path / "a.json"
    live = tmp_path / f".a.json.tmp-{os.getppid()}-abcd1234"
    live.write_text("in progress")
    assert remove_stale_temps(target) == [] and live.exists()
