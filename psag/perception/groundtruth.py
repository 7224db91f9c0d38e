"""The corpus ground truth of one video as perception sees it: read by the `oracle` backend
(to corrupt it) and by evaluation (to score against it), through psag.corpus.reader's accessor.
"""
from __future__ import annotations

import pathlib
from dataclasses import dataclass

import numpy as np

from psag.contracts import NODES, ContractError
from psag.geometry import pose_matrix
from psag.perception.errors import PerceptionError


@dataclass
class GroundTruth:
    depth: np.ndarray             # (T, H, W) m
    instance: np.ndarray          # (T, H, W) uint16, 0 = room
    names: dict[int, str]         # instance id -> node name (e.g. 'right_hand', 'cucumber.1')
    category: dict[int, str]      # instance id -> object category (the node's label, e.g. 'hand')
    K: np.ndarray                 # 3x3
    world_from_camera: np.ndarray  # (T, 4, 4), for evaluation only
    particles: np.ndarray         # (T, P, 3) world
    particle_instance: np.ndarray  # (T, P) instance id of each particle
    poses: dict[str, np.ndarray]  # node name -> (T, 4, 4) world pose (NaN where the node is absent)
    material: frozenset[str]      # node names backed by particles

    @property
    def frames(self) -> int:
        return self.depth.shape[0]

    def static_ids(self, tol_m: float = 1e-4) -> set[int]:
        """Instance ids whose object never moves (room, table, ...): the evaluation's static scene."""
        out = {0}
        for k, name in self.names.items():
            P = self.poses.get(name)
            if P is None or name in self.material or name.split(".")[0] in self.material:
                continue
            ok = P[~np.isnan(P[:, 0, 0])]
            if len(ok) and np.abs(ok - ok[0]).max() < tol_m:
                out.add(k)
        return out


def read_ground_truth(video_dir: str | pathlib.Path, video_id: str = "") -> GroundTruth:
    """The video's ground truth through the corpus reader's accessor (evaluation and oracle only)."""
    from psag.corpus.errors import CorpusError
    from psag.corpus.reader import GT_STORE, CorpusVideo
    video = CorpusVideo(video_dir, video_id or None)
    who, path = video.id, video.folder / GT_STORE
    try:
        store = video.ground_truth()
        arrays = {n: store.array(n) for n in ("depth", "instance", "intrinsics", "world_from_camera",
                                               "particles", "particle_instance")}
        attrs = store.attrs
        bodies = dict(store.frames("particles").attrs).get("bodies", {})
        nodes = NODES.read(store.nodes_path) if store.nodes_path.is_file() else None
    except (CorpusError, ContractError) as exc:
        raise PerceptionError(f"video {who!r}: no usable ground truth at {path} ({exc})") from None
    depth, inst = arrays["depth"], arrays["instance"]
    names = {int(k): v for k, v in attrs["labels"].items() if int(k) != 0}
    T = depth.shape[0]
    category = {k: n.split(".")[0] for k, n in names.items()}
    poses: dict[str, np.ndarray] = {}
    material = set(bodies.keys())
    if nodes is not None:
        for r in nodes.select(["frame", "node", "label", "pos_world", "quat_world", "n_points"]).to_pylist():
            P = poses.setdefault(r["node"], np.full((T, 4, 4), np.nan))
            P[r["frame"]] = pose_matrix(r["pos_world"], r["quat_world"])
            for k, n in names.items():
                if n == r["node"]:
                    category[k] = r["label"]
            if r["n_points"] is not None:
                material.add(r["node"])
    return GroundTruth(depth=depth.astype(np.float32), instance=inst, names=names, category=category,
                       K=np.asarray(arrays["intrinsics"][0], float),
                       world_from_camera=arrays["world_from_camera"].astype(float),
                       particles=arrays["particles"], particle_instance=arrays["particle_instance"],
                       poses=poses, material=frozenset(material))
