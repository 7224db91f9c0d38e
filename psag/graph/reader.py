"""Reading the graph stage's output (data/graph/<video>/, written by psag.graph.stage): the PSAG
as its three contract tables."""
from __future__ import annotations

import os
import pathlib

import pyarrow as pa

from psag.contracts import EDGES, NODES, SUBTASKS


def read_psag(folder: str | os.PathLike) -> tuple[pa.Table, pa.Table, pa.Table]:
    """(nodes, edges, subtasks) of one video's PSAG, each checked against its contract."""
    folder = pathlib.Path(folder)
    return (NODES.read(folder / "nodes.parquet"), EDGES.read(folder / "edges.parquet"),
            SUBTASKS.read(folder / "subtasks.parquet"))
