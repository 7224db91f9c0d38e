"""Reading the perceive stage's output (data/perceive/<video>/percept.zarr, written by
psag.perception.stage.write_percept): what the depth and graph stages know of a percept."""
from __future__ import annotations

import os
import pathlib

import numpy as np
from psag.contracts import open_frames, read_attrs, read_frames
from psag.perception.contracts import PERCEPT_ARRAYS
from psag.perception.errors import PerceptionError

PERCEPT_STORE = "percept.zarr"


class PerceptStore:
    """One video's percept: its frame arrays (rgb, depth_raw, instance, flows, points), the track
    labels, the intrinsics and the backend that made it."""

    def __init__(self, folder: str | os.PathLike, video_id: str | None = None):
        self.folder = pathlib.Path(folder)
        self.id = video_id or self.folder.name
        self.path = self.folder / PERCEPT_STORE

    def _check(self) -> None:
        if not self.path.exists():
            raise PerceptionError(f"video {self.id!r}: no percept at {self.path} (run the perceive stage first)")

    @property
    def attrs(self) -> dict:
        self._check()
        return read_attrs(self.path)

    def frames(self, name: str, dims=None):
        self._check()
        return open_frames(self.path, name, dims)

    def array(self, name: str, dims=None) -> np.ndarray:
        """A whole frame array, every chunk checked against its checksum."""
        self._check()
        return read_frames(self.path, name, dims)

    def tracks(self) -> dict[int, str]:
        """Track id -> label (the instance ids of the `instance` masks)."""
        return {int(k): v for k, v in self.attrs["tracks"].items()}

    def K(self) -> np.ndarray:
        i = self.attrs["intrinsics"]
        return np.array([[i["fx"], 0, i["cx"]], [0, i["fy"], i["cy"]], [0, 0, 1.0]])

    def read(self) -> dict:
        """Every percept array checked against its contract, with K, labels and the attributes."""
        self._check()
        out = {name: read_frames(self.path, name, dims, dtype, units)
               for name, (dims, dtype, units) in PERCEPT_ARRAYS.items()}
        out["attrs"] = self.attrs
        out["K"] = self.K()
        out["labels"] = self.tracks()
        return out
