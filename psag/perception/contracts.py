"""The perceive stage's data products: percept.zarr arrays and the tracks/detections tables (v1).

percept.zarr (one chunk per frame): rgb (frame, y, x, c) uint8; depth_raw (frame, y, x) float32 m
(with intrinsics); instance (frame, y, x) uint16, 0 = no object, k = track k (labels in the group's
`tracks` attribute); flow_fwd / flow_bwd (frame, y, x, uv) float32 px, frame t holding the flow
t -> t+1 (fwd) and t+1 -> t (bwd), T-1 frames; flow_valid (frame, y, x) bool forward-backward
consistent; points (frame, y, x, xyz) float32 m, the semantic point cloud in the camera frame
(label of a point: its pixel's `instance`).
"""
from __future__ import annotations

import pyarrow as pa

from psag.contracts import TableContract

BOX = pa.list_(pa.int32(), 4)
SOURCES = frozenset({"detected", "carried"})


def _f(name, type_, nullable=False, doc=""):
    return pa.field(name, type_, nullable=nullable, metadata={b"doc": doc.encode()} if doc else None)


TRACKS = TableContract(
    name="perceive_tracks", version=1,
    fields=(
        _f("frame", pa.int32()), _f("track", pa.int32(), doc="instance id in percept.zarr/instance"),
        _f("label", pa.string(), doc="prompt phrase"),
        _f("score", pa.float32(), nullable=True, doc="detector confidence; null when carried by flow"),
        _f("source", pa.string(), doc="detected | carried"),
        _f("area_px", pa.int32(), doc="pixels of the track in this frame's instance map"),
        _f("box", BOX, doc="x0, y0, x1, y1 px of its pixels"),
        _f("depth_median_m", pa.float32(), nullable=True, doc="median raw depth of its pixels"),
    ),
    allowed={"source": SOURCES},
)

DETECTIONS = TableContract(
    name="perceive_detections", version=1,
    fields=(
        _f("frame", pa.int32()), _f("index", pa.int32(), doc="order of the detection in its frame"),
        _f("label", pa.string()), _f("score", pa.float32()), _f("box", BOX, doc="x0, y0, x1, y1 px"),
        _f("area_px", pa.int32()),
        _f("track", pa.int32(), nullable=True, doc="the track it joined; null if dropped"),
    ),
)

PERCEPT_ARRAYS = {
    "rgb": (("frame", "y", "x", "c"), "uint8", "1"),
    "depth_raw": (("frame", "y", "x"), "float32", "m"),
    "instance": (("frame", "y", "x"), "uint16", "1"),
    "flow_fwd": (("frame", "y", "x", "uv"), "float32", "px"),
    "flow_bwd": (("frame", "y", "x", "uv"), "float32", "px"),
    "flow_valid": (("frame", "y", "x"), "bool", "1"),
    "points": (("frame", "y", "x", "xyz"), "float32", "m"),
}
