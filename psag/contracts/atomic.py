"""Atomic writes: build the artifact beside its final path, fsync it, then rename it into place.

A killed run leaves either the old artifact or the new one, never half of one. Directories (Zarr
stores) are swapped with renameat2(RENAME_EXCHANGE) where the kernel and file system allow it, else
with two renames (the old one is moved aside first, so it is never deleted before the new one is in).
"""
from __future__ import annotations

import contextlib
import ctypes
import errno
import json
import os
import pathlib
import shutil
import uuid
from typing import Any, Iterator

from .errors import ContractError

_TMP_TAG = ".tmp-"


def _temp_sibling(path: pathlib.Path) -> pathlib.Path:
    return path.with_name(f".{path.name}{_TMP_TAG}{os.getpid()}-{uuid.uuid4().hex[:8]}")


def _fsync_dir(path: pathlib.Path) -> None:
    fd = os.open(path, os.O_RDONLY | os.O_DIRECTORY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


def _fsync_file(path: str | os.PathLike) -> None:
    fd = os.open(path, os.O_RDONLY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


def _fsync_tree(path: pathlib.Path) -> None:
    """fsync every file and folder below `path` (and itself), bottom-up."""
    for root, _dirs, files in os.walk(path, topdown=False):
        for name in files:
            _fsync_file(os.path.join(root, name))
        _fsync_dir(pathlib.Path(root))


def _pid_alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


def remove_stale_temps(path: pathlib.Path) -> list[pathlib.Path]:
    """Delete temporaries of `path` left by writers that no longer run (a killed earlier run)."""
    removed = []
    if not path.parent.is_dir():
        return removed
    for tmp in path.parent.glob(f".{path.name}{_TMP_TAG}*"):
        try:
            pid = int(tmp.name[len(f".{path.name}{_TMP_TAG}"):].split("-")[0])
        except ValueError:
            continue
        if pid != os.getpid() and not _pid_alive(pid):
            shutil.rmtree(tmp, ignore_errors=True) if tmp.is_dir() else tmp.unlink(missing_ok=True)
            removed.append(tmp)
    return removed


def _rename_exchange(a: pathlib.Path, b: pathlib.Path) -> bool:
    """Swap two paths atomically; False where renameat2 or RENAME_EXCHANGE is unavailable."""
    try:
        libc = ctypes.CDLL(None, use_errno=True)
        renameat2 = libc.renameat2
    except (OSError, AttributeError):
        return False
    renameat2.argtypes = [ctypes.c_int, ctypes.c_char_p, ctypes.c_int, ctypes.c_char_p, ctypes.c_uint]
    at_fdcwd, rename_exchange = -100, 2
    if renameat2(at_fdcwd, os.fsencode(a), at_fdcwd, os.fsencode(b), rename_exchange) == 0:
        return True
    err = ctypes.get_errno()
    if err in (errno.EINVAL, errno.ENOSYS, errno.EOPNOTSUPP, errno.EXDEV):
        return False
    raise OSError(err, f"renameat2 exchange of {a} and {b}: {os.strerror(err)}")


def _install_dir(tmp: pathlib.Path, path: pathlib.Path) -> None:
    if not path.exists():
        os.rename(tmp, path)
    elif path.is_dir() and _rename_exchange(tmp, path):
        shutil.rmtree(tmp)  # tmp now holds the old directory
    else:
        old = _temp_sibling(path)
        os.rename(path, old)
        try:
            os.rename(tmp, path)
        except BaseException:
            os.rename(old, path)  # put the old artifact back
            raise
        shutil.rmtree(old) if old.is_dir() else old.unlink()
    _fsync_dir(path.parent)


@contextlib.contextmanager
def atomic_path(path: str | os.PathLike, directory: bool = False) -> Iterator[pathlib.Path]:
    """Yield a temporary path beside `path`; on success it replaces `path`, on error it is removed.

    With directory=True the temporary is an (empty, created) folder, for Zarr stores and the like;
    otherwise it is a file path that the caller creates.
    """
    path = pathlib.Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    remove_stale_temps(path)
    tmp = _temp_sibling(path)
    if directory:
        tmp.mkdir()
    try:
        yield tmp
        if directory:
            _fsync_tree(tmp)
            _install_dir(tmp, path)
        else:
            if not tmp.exists():
                raise FileNotFoundError(f"atomic write of {path}: the writer created nothing at {tmp}")
            if tmp.is_dir():
                raise IsADirectoryError(f"atomic write of {path}: wrote a folder; use directory=True")
            _fsync_file(tmp)
            os.replace(tmp, path)
            _fsync_dir(path.parent)
    except OSError as exc:
        if exc.filename is None:  # write(), fsync(): ENOSPC and the like say nothing of the file
            raise type(exc)(exc.errno, exc.strerror or str(exc), str(path)) from exc
        raise
    finally:
        if tmp.exists():
            shutil.rmtree(tmp, ignore_errors=True) if tmp.is_dir() else tmp.unlink(missing_ok=True)


def write_bytes(path: str | os.PathLike, data: bytes) -> pathlib.Path:
    with atomic_path(path) as tmp:
        tmp.write_bytes(data)
    return pathlib.Path(path)


def write_text(path: str | os.PathLike, text: str) -> pathlib.Path:
    return write_bytes(path, text.encode())


def read_json(path: str | os.PathLike) -> Any:
    """The JSON document at `path`; a missing or malformed file is an error naming it."""
    path = pathlib.Path(path)
    try:
        return json.loads(path.read_bytes())
    except FileNotFoundError:
        raise ContractError(f"{path}: no such file") from None
    except (ValueError, UnicodeDecodeError) as exc:  # JSONDecodeError says where, not which file
        raise ContractError(f"{path}: not valid JSON ({exc})") from None
    except OSError as exc:
        raise ContractError(f"{path}: unreadable ({exc.strerror or exc})") from None


def write_json(path: str | os.PathLike, obj: Any) -> pathlib.Path:
    """JSON with sorted keys and a final newline (stable bytes, so DVC and git see real changes only)."""
    return write_text(path, json.dumps(obj, indent=2, sort_keys=True, allow_nan=False) + "\n")
