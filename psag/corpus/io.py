"""Writing one recorded demonstration: video.mp4 with calibration.yaml and prompt.txt (what a user
would give: psag.corpus.calibration, psag.corpus.prompt), gt.zarr, Parquet ground truth, meta.json.

Each artifact is built beside its final path and renamed into place (psag.contracts), and
meta.json comes last, so a video folder with a meta.json is complete.

gt.zarr (one chunk per frame): depth (frame, y, x) float32 m (z along the optical axis);
instance (frame, y, x) uint16 with the label table in the group's `labels` attribute (0 = room);
intrinsics (frame, 3, 3) px; world_from_camera (frame, 4, 4) (OpenCV camera axes);
particles (frame, particle, xyz) float32 m and particle_instance (frame, particle) uint16.
nodes.parquet and edges.parquet follow the PSAG contracts (psag.contracts NODES, EDGES), with the
engine's tool wrench on the edges from a collider to the material it touches; wrench.parquet
holds the wrench of every collider per frame.
"""
from __future__ import annotations

import os
import pathlib
import tempfile

import cv2
import numpy as np
import pyarrow as pa

from psag.contracts import EDGES, NODES, TableContract, atomic_path, atomic_zarr, write_frames, write_json
from psag.contracts.frames import intrinsics as intrinsics_attr
from psag.corpus.demo import Recording
from psag.geometry import pose_matrix, pose_of

VEC3 = pa.list_(pa.float64(), 3)
WRENCH = TableContract(
    name="corpus_wrench", version=1,
    fields=(pa.field("frame", pa.int32(), nullable=False), pa.field("time", pa.float64(), nullable=False),
            pa.field("collider", pa.string(), nullable=False),
            pa.field("force", VEC3, nullable=False, metadata={b"doc": b"N, by the material on the collider, world"}),
            pa.field("torque", VEC3, nullable=False, metadata={b"doc": b"N m, about the collider origin, world"}),
            pa.field("work", pa.float64(), nullable=False, metadata={b"doc": b"J, by the collider on the material"}),
            pa.field("origin", VEC3, nullable=False, metadata={b"doc": b"m, collider origin, world"})),
)


def write_video(path: pathlib.Path, frames: list[np.ndarray], fps: float) -> None:
    """MP4 (mp4v) through OpenCV, written in a temporary folder beside `path` then renamed."""
    h, w = frames[0].shape[:2]
    with atomic_path(path) as tmp, tempfile.TemporaryDirectory(dir=path.parent) as d:
        staged = pathlib.Path(d) / "video.mp4"
        writer = cv2.VideoWriter(str(staged), cv2.VideoWriter_fourcc(*"mp4v"), float(fps), (w, h))
        if not writer.isOpened():
            raise RuntimeError(f"OpenCV could not open an MP4 writer for {path}")
        for f in frames:
            writer.write(np.ascontiguousarray(f[..., ::-1]))
        writer.release()
        os.replace(staged, tmp)


def write_user_inputs(out_dir: pathlib.Path, rec: Recording) -> dict[str, str]:
    """Beside the video, what a user's calibrated camera and typed prompt give: the intrinsics of the
    first frame's camera (the corpus camera's intrinsics are fixed; its pose wobbles) and the prompt."""
    from psag.corpus.calibration import CALIBRATION_FILE, write_calibration
    from psag.corpus.prompt import PROMPT_FILE, parse_prompt, write_prompt
    cam = rec.cameras[0]
    return {"calibration": str(write_calibration(out_dir / CALIBRATION_FILE, cam.K, cam.width, cam.height)),
            "prompt": str(write_prompt(out_dir / PROMPT_FILE, parse_prompt(rec.world.spec.detection_prompt())))}


def write_gt(path: pathlib.Path, rec: Recording, fps: float) -> None:
    cams = rec.cameras
    K = cams[0].K
    attrs = {"labels": {str(k): v for k, v in sorted(rec.labels.items())}, "fps": fps, "units": "SI",
             "camera_convention": "OpenCV (x right, y down, z forward); world z up",
             "times_s": [float(t) for t in rec.times]}
    intr = intrinsics_attr(K[0, 0], K[1, 1], K[0, 2], K[1, 2], cams[0].width, cams[0].height)
    with atomic_zarr(path, attrs) as g:
        write_frames(g, "depth", np.stack(rec.depth).astype(np.float32), ("frame", "y", "x"), "m", intrinsics=intr)
        write_frames(g, "instance", np.stack(rec.instance).astype(np.uint16), ("frame", "y", "x"), "1", intrinsics=intr)
        write_frames(g, "intrinsics", np.stack([c.K for c in cams]).astype(np.float32), ("frame", "row", "col"), "px")
        write_frames(g, "world_from_camera", np.stack([c.world_from_camera for c in cams]).astype(np.float32),
                     ("frame", "row", "col"), "m")
        write_frames(g, "particles", np.stack(rec.particles).astype(np.float32), ("frame", "particle", "xyz"), "m",
                     spacing_m=rec.world.spacing,
                     bodies={b: [v.index.start, v.index.stop] for b, v in rec.world.bodies.items()})
        write_frames(g, "particle_instance", np.stack(rec.particle_ids).astype(np.uint16), ("frame", "particle"), "1")


def node_rows(rec: Recording) -> list[dict]:
    """Nodes with receptacle-frame poses, NUNOCS sizes and interaction levels filled in."""
    spec = rec.world.spec
    receptacles = spec.names(role="receptacle")
    rname = receptacles[0] if receptacles else None
    levels = interaction_levels(rec)
    by_frame = {}
    for r in rec.nodes:
        by_frame.setdefault(r["frame"], {})[r["node"]] = r
    rows = []
    for r in rec.nodes:
        row = dict(r)
        row["level"] = levels.get(r["node"])
        rec_row = by_frame[r["frame"]].get(rname) if rname else None
        if rec_row is not None:
            Tr = pose_matrix(rec_row["pos_world"], rec_row["quat_world"])
            T = np.linalg.inv(Tr) @ pose_matrix(r["pos_world"], r["quat_world"])
            p, q = pose_of(T)
            row.update(receptacle=rname, pos_receptacle=p.tolist(), quat_receptacle=q.tolist())
        else:
            row.update(receptacle=None, pos_receptacle=None, quat_receptacle=None)
        scale = np.asarray(r["scale"], float)
        row["size_nunocs"] = (scale / scale.max()).tolist() if scale.max() > 0 else None
        rows.append(row)
    return rows


def interaction_levels(rec: Recording) -> dict[str, int]:
    """Hops from a hand over contacts seen at any frame (0 = a hand); pieces count as their body."""
    spec = rec.world.spec
    adj: dict[str, set[str]] = {}
    for _, c in rec.contacts:
        adj.setdefault(c.src, set()).add(c.dst)
        adj.setdefault(c.dst, set()).add(c.src)
    level = {h: 0 for h in spec.names(role="hand")}
    frontier = list(level)
    while frontier:
        nxt = []
        for n in frontier:
            for m in adj.get(n, ()):
                if m not in level:
                    level[m] = level[n] + 1
                    nxt.append(m)
        frontier = nxt
    return level


def edge_rows(rec: Recording) -> list[dict]:
    """Contact edges; an edge from a collider to material carries the engine's wrench (by src on dst)."""
    wrench = {(w["frame"], w["collider"]): w for w in rec.wrench}
    cols = set(rec.world.sim_scene.colliders[i].name for i in range(len(rec.world.sim_scene.colliders)))
    bodies = set(rec.world.bodies)
    # a collider touching several pieces shares its wrench by the number of touching particles
    share: dict[tuple[int, str], int] = {}
    for f, c in rec.contacts:
        if c.src in cols and c.dst.split(".")[0] in bodies and c.distance <= rec.threshold:
            share[(f, c.src)] = share.get((f, c.src), 0) + max(1, len(c.region_dst))
    centroid = {(r["frame"], r["node"]): np.asarray(r["pos_world"]) for r in rec.nodes}
    rows = []
    for f, c in rec.contacts:
        row = dict(frame=f, time=float(rec.times[f]), src=c.src, dst=c.dst, relation="contact",
                   contact=bool(c.distance <= rec.threshold), min_distance=float(c.distance),
                   closest_src=c.closest_src.tolist(), closest_dst=c.closest_dst.tolist(),
                   contact_points=c.region_dst.astype(np.float32).tolist() if len(c.region_dst) else None,
                   contact_normal=c.normal.tolist() if c.normal is not None else None,
                   force=None, torque=None)
        w = wrench.get((f, c.src))
        if w is not None and row["contact"] and (f, c.src) in share and c.dst.split(".")[0] in bodies:
            k = max(1, len(c.region_dst)) / share[(f, c.src)]
            F_mat_on_tool = np.asarray(w["force"]) * k
            tau_o = np.asarray(w["torque"]) * k
            o, ctr = np.asarray(w["origin"]), centroid[(f, c.dst)]
            row["force"] = (-F_mat_on_tool).tolist()
            row["torque"] = (-(tau_o + np.cross(o - ctr, F_mat_on_tool))).tolist()
        rows.append(row)
    for f, parent, child in rec.splits:
        rows.append(dict(frame=f, time=float(rec.times[f]), src=parent, dst=child, relation="split",
                         contact=False, min_distance=0.0))
    return rows


def write_tables(out_dir: pathlib.Path, rec: Recording) -> dict[str, str]:
    paths = {"nodes": out_dir / "nodes.parquet", "edges": out_dir / "edges.parquet",
             "wrench": out_dir / "wrench.parquet"}
    NODES.write(node_rows(rec), paths["nodes"])
    EDGES.write(edge_rows(rec), paths["edges"])
    WRENCH.write(rec.wrench, paths["wrench"])
    return {k: str(v) for k, v in paths.items()}


def write_meta(path: pathlib.Path, rec: Recording, video: str, cfg_slice: dict) -> None:
    spec = rec.world.spec
    roles = {}
    for o in spec.objects:
        roles.setdefault(o.role, []).append(o.name)
    meta = {
        "video": video, "task": spec.task, "scene": spec.name, "scene_digest": spec.digest,
        "fps": rec.fps, "frames": len(rec.times),
        "width": rec.cameras[0].width, "height": rec.cameras[0].height,
        "roles_for_evaluation_only": roles,
        "labels": {str(k): v for k, v in sorted(rec.labels.items())},
        "phases": [{"label": a, "t_start": float(b), "t_end": float(c)} for a, b, c in rec.plan.phases],
        "particles": int(sum(len(b.points) for b in rec.world.sim_scene.bodies)),
        "grid_dx_m": rec.world.dx, "dt_s": rec.world.sim_scene.config.dt,
        "substeps_per_step": rec.world.sim_scene.config.substeps,
        "contact_threshold_m": rec.threshold,
        "success": rec.outcome, "params": cfg_slice,
    }
    write_json(path, meta)
