"""Reading the depth stage's output (data/depth/<video>/depth.zarr, written by psag.depth.stage):
consistent depth with its intrinsics, the estimated camera poses, the world point cloud."""
from __future__ import annotations

import os
import pathlib

import numpy as np
from psag.contracts import open_frames, read_attrs, read_frames

DEPTH_STORE = "depth.zarr"


class DepthStore:
    def __init__(self, folder: str | os.PathLike, video_id: str | None = None):
        self.folder = pathlib.Path(folder)
        self.id = video_id or self.folder.name
        self.path = self.folder / DEPTH_STORE

    def exists(self) -> bool:
        return self.path.is_dir()

    @property
    def attrs(self) -> dict:
        return read_attrs(self.path)

    def frames(self, name: str, dims=None):
        return open_frames(self.path, name, dims)

    def array(self, name: str, dims=None) -> np.ndarray:
        """A whole frame array, every chunk checked against its checksum."""
        return read_frames(self.path, name, dims)

    def intrinsics(self) -> dict | None:
        """fx, fy, cx, cy, width, height: on the `depth` array, else on the group."""
        return self.frames("depth").attrs.get("intrinsics") or self.attrs.get("intrinsics")

    def K(self) -> np.ndarray | None:
        i = self.intrinsics()
        return None if not i else np.array([[i["fx"], 0, i["cx"]], [0, i["fy"], i["cy"]], [0, 0, 1.0]])
