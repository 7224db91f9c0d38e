"""Data contracts between stages: atomic writes, the Zarr frame layout, versioned Parquet tables."""
from .atomic import atomic_path, read_json, remove_stale_temps, write_bytes, write_json, write_text
from .errors import ContractError
from .frames import (atomic_zarr, create_frames, intrinsics, intrinsics_matrix, open_frames, read_attrs,
                     read_frames, write_frames)
from .psag_tables import EDGES, NODES, ROLES, SUBTASKS, TABLES
from .tables import TableContract

__all__ = [
    "atomic_path", "read_json", "remove_stale_temps", "write_bytes", "write_json", "write_text", "ContractError",
    "atomic_zarr", "create_frames", "intrinsics", "intrinsics_matrix", "open_frames", "read_attrs",
    "read_frames", "write_frames",
    "EDGES", "NODES", "ROLES", "SUBTASKS", "TABLES", "TableContract",
]
