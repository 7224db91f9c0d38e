"""Zarr v3 layout for per-frame tensors (depth, masks, flow, particle states).

Axis 0 is always `frame` and each frame is its own chunk, so a reader of one frame touches one
chunk and a writer can stream frames as they are rendered. Every array carries `dimension_names`
and a `units` attribute; camera arrays may carry `intrinsics` ({fx, fy, cx, cy, width, height}).
Stores are written in a temporary folder beside their final path and swapped in atomically.

Integrity: every chunk ends in a crc32c of its compressed bytes (zarr's crc32c codec after blosc)
and every chunk is stored, even one equal to the fill value, so `read_frames` can tell a missing
chunk (zarr alone would read it as zeros) and an altered one (a checksum mismatch) and name the
file, array and chunk. A store written without checksums is refused: re-run its stage.
"""
from __future__ import annotations

import contextlib
import os
import pathlib
from typing import Any, Iterator, Sequence

import numpy as np
import zarr
import zarr.codecs

from .atomic import atomic_path
from .errors import ContractError

FRAME_DTYPES = frozenset(np.dtype(t) for t in
                         ("float32", "float16", "uint8", "uint16", "int32", "uint32", "bool"))
INTRINSIC_KEYS = ("fx", "fy", "cx", "cy", "width", "height")


def _compressors() -> tuple:
    return (zarr.codecs.BloscCodec(cname="zstd", clevel=3, shuffle="bitshuffle"), zarr.codecs.Crc32cCodec())


@contextlib.contextmanager
def atomic_zarr(path: str | os.PathLike, attributes: dict | None = None) -> Iterator[zarr.Group]:
    """A new Zarr v3 group that appears at `path` only when the block ends without error."""
    with atomic_path(path, directory=True) as tmp:
        yield zarr.open_group(str(tmp), mode="w", zarr_format=3, attributes=attributes or {})


def create_frames(group: zarr.Group, name: str, n_frames: int, frame_shape: Sequence[int],
                  dtype: Any, dims: Sequence[str], units: str, fill_value: Any = 0,
                  **attrs: Any) -> zarr.Array:
    """An empty per-frame array (frame, *frame_shape) with one chunk per frame, to fill frame by frame."""
    dtype = np.dtype(dtype)
    shape = (int(n_frames), *(int(s) for s in frame_shape))
    dims = tuple(dims)
    if dtype not in FRAME_DTYPES:
        raise ContractError(f"array {name!r}: dtype {dtype} not allowed for frame tensors "
                            f"(use one of {sorted(str(d) for d in FRAME_DTYPES)})")
    if len(dims) != len(shape) or dims[0] != "frame":
        raise ContractError(f"array {name!r}: dims {dims} must start with 'frame' and name all "
                            f"{len(shape)} axes of shape {shape}")
    if not units:
        raise ContractError(f"array {name!r}: units must be given (e.g. 'm', '1', 'px')")
    if "intrinsics" in attrs:
        check_intrinsics(attrs["intrinsics"], f"array {name!r}")
    return group.create_array(name, shape=shape, chunks=(1, *shape[1:]), dtype=dtype,
                              compressors=_compressors(), fill_value=fill_value,
                              dimension_names=dims, attributes={"units": units, **attrs},
                              config={"write_empty_chunks": True})  # a missing chunk is then damage


def write_frames(group: zarr.Group, name: str, data: np.ndarray, dims: Sequence[str], units: str,
                 **attrs: Any) -> zarr.Array:
    """A whole per-frame array at once (data of shape (frame, ...))."""
    data = np.asarray(data)
    arr = create_frames(group, name, data.shape[0], data.shape[1:], data.dtype, dims, units, **attrs)
    arr[...] = data
    return arr


def intrinsics(fx: float, fy: float, cx: float, cy: float, width: int, height: int) -> dict:
    """Pinhole intrinsics (OpenCV convention, pixels) as a JSON attribute."""
    return {"fx": float(fx), "fy": float(fy), "cx": float(cx), "cy": float(cy),
            "width": int(width), "height": int(height)}


def intrinsics_matrix(attr: dict) -> np.ndarray:
    return np.array([[attr["fx"], 0.0, attr["cx"]], [0.0, attr["fy"], attr["cy"]], [0.0, 0.0, 1.0]])


def check_intrinsics(attr: Any, where: str) -> None:
    if not isinstance(attr, dict) or any(k not in attr for k in INTRINSIC_KEYS):
        raise ContractError(f"{where}: intrinsics must hold {INTRINSIC_KEYS}, got {attr!r}")
    if attr["fx"] <= 0 or attr["fy"] <= 0 or attr["width"] <= 0 or attr["height"] <= 0:
        raise ContractError(f"{where}: intrinsics need positive focal lengths and size, got {attr!r}")


def open_frames(path: str | os.PathLike, name: str, dims: Sequence[str] | None = None,
                dtype: Any = None, units: str | None = None) -> zarr.Array:
    """A per-frame array of the store at `path`, checked against the layout (and the given expectations)."""
    path = pathlib.Path(path)
    where = f"{path}: array {name!r}"
    group = _open_group(path)
    if group.metadata.zarr_format != 3:
        raise ContractError(f"{path}: Zarr format {group.metadata.zarr_format}, expected 3")
    if name not in group:
        raise ContractError(f"{path}: missing array {name!r} (has {sorted(group.array_keys())})")
    arr = group[name]
    got_dims = tuple(arr.metadata.dimension_names or ())
    if not got_dims or got_dims[0] != "frame":
        raise ContractError(f"{where}: dimension_names {got_dims} must start with 'frame'")
    if dims is not None and got_dims != tuple(dims):
        raise ContractError(f"{where}: dimension_names {got_dims}, expected {tuple(dims)}")
    if arr.chunks != (1, *arr.shape[1:]):
        raise ContractError(f"{where}: chunks {arr.chunks}, expected one chunk per frame")
    if dtype is not None and arr.dtype != np.dtype(dtype):
        raise ContractError(f"{where}: dtype {arr.dtype}, expected {np.dtype(dtype)}")
    got_units = arr.attrs.get("units")
    if not got_units:
        raise ContractError(f"{where}: attribute 'units' missing")
    if units is not None and got_units != units:
        raise ContractError(f"{where}: units {got_units!r}, expected {units!r}")
    if "intrinsics" in arr.attrs:
        check_intrinsics(arr.attrs["intrinsics"], where)
    if not any(isinstance(c, zarr.codecs.Crc32cCodec) for c in arr.metadata.codecs):
        raise ContractError(f"{where}: chunks carry no crc32c checksum (written by an older version); "
                            "re-run the stage that wrote it")
    return arr


def _open_group(path: pathlib.Path) -> zarr.Group:
    try:
        return zarr.open_group(str(path), mode="r")
    except (FileNotFoundError, NotADirectoryError, zarr.errors.GroupNotFoundError) as exc:
        raise ContractError(f"{path}: not a Zarr group ({exc})") from None
    except (ValueError, TypeError, KeyError, OSError) as exc:  # a damaged zarr.json (JSONDecodeError, ...)
        raise ContractError(f"{path}: unreadable Zarr metadata ({type(exc).__name__}: {exc})") from None


def read_attrs(path: str | os.PathLike) -> dict:
    """The group attributes of the store at `path` (an unreadable store is an error naming it)."""
    path = pathlib.Path(path)
    return dict(_open_group(path).attrs)


def _chunk_path(path: pathlib.Path, name: str, arr: zarr.Array, frame: int) -> pathlib.Path:
    return path / name / arr.metadata.encode_chunk_key((frame,) + (0,) * (arr.ndim - 1))


def read_frames(path: str | os.PathLike, name: str, dims: Sequence[str] | None = None,
                dtype: Any = None, units: str | None = None) -> np.ndarray:
    """The whole per-frame array `name` of the store at `path`, checked against the layout and
    every chunk against its checksum: a missing or altered chunk is a ContractError naming it."""
    path = pathlib.Path(path)
    arr = open_frames(path, name, dims, dtype, units)
    where = f"{path}: array {name!r}"
    if arr.size:
        for frame in range(arr.shape[0]):
            chunk = _chunk_path(path, name, arr, frame)
            if not chunk.is_file():
                raise ContractError(f"{where}: chunk {chunk.relative_to(path / name)} (frame {frame}) is missing")
    try:
        return arr[...]
    except Exception:  # find the chunk: zarr's errors name none (checksum, blosc -1, I/O)
        for frame in range(arr.shape[0]):
            try:
                arr[frame]
            except Exception as exc:
                chunk = _chunk_path(path, name, arr, frame).relative_to(path / name)
                raise ContractError(f"{where}: chunk {chunk} (frame {frame}) is damaged "
                                    f"({type(exc).__name__}: {exc})") from None
        raise
