"""Eq. 1 again at real scale: psag.ground's optimiser on the transferred PSAG (cell frame, test sizes).

The transferred PSAG (psag.transfer.transferred) is grounded as the ground stage grounds a video's
PSAG: its twin is built from the test objects' categories and real extents, the reference twists
from the mapped trajectory, and Adam minimises Eq. 1 per subtask. The grounded nodes (the optimal
trajectory, its forces on the edges) are written beside it; the tool's grounded poses and the
force on it then drive the program.
"""
from __future__ import annotations

import pathlib
import time

from psag.contracts import EDGES, NODES, SUBTASKS


def reoptimise(psag_dir: pathlib.Path, shapes_dir: pathlib.Path, cfg, scene: str, out_dir: pathlib.Path) -> dict:
    """Ground the PSAG in `psag_dir` into `out_dir` (nodes, edges, subtasks); the loss before and after per subtask."""
    from psag.ground import augment
    from psag.ground.pipeline import ground_psag
    from psag.ground.reference import load_psag
    from psag.ground.stage import loss_summary
    from psag.ground.twin import Library

    t0 = time.perf_counter()
    psag = load_psag(pathlib.Path(psag_dir), scene)
    run = ground_psag(psag, Library.load(pathlib.Path(shapes_dir)), cfg)
    twin, g = run.twin, run.result
    names = [c.name for c in twin.scene.colliders]
    out_dir = pathlib.Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    NODES.write(augment.node_rows(psag, g, names), out_dir / "nodes.parquet")
    EDGES.write(augment.edge_rows(psag, g, names), out_dir / "edges.parquet")
    SUBTASKS.write(psag.tables["subtasks"], out_dir / "subtasks.parquet")
    return {"actuated": twin.actuated, "subtasks": loss_summary(g.history),
            "seconds": round(time.perf_counter() - t0, 2)}
