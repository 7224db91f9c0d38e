"""Per-object world point clouds of every frame, from depth + instance masks + intrinsics + camera poses.

Sources (GraphConfig.source): `gt` reads the corpus's gt.zarr (depth, instance, intrinsics,
world_from_camera, labels: the labelled upper bound, for videos with ground truth); `depth` reads
the depth stage's data/depth/<video>/depth.zarr (depth with its intrinsics, world_from_camera: its
world is camera 0's frame) and the perceive stage's data/perceive/<video>/percept.zarr (instance
masks, track labels in the `tracks` attribute; detections under the anchored table plane are
background and tracks a tracker broke are joined again (psag.graph.tracks); a label held by
several tracks names them label_<track>; the frame rate), and nothing of the corpus's ground truth. Both give the same
Observation, so everything downstream is blind to where the points came from.
Perceived depth is anchored on the table (psag.graph.anchor: per-frame scale from the table plane,
a z-up world with the table at z = 0) when a track carries the support label, and its clouds are
made robust (psag.graph.clean: mask borders and depth edges out, outliers and stray clusters out).
"""
from __future__ import annotations

import pathlib
from dataclasses import dataclass

import numpy as np
import open3d as o3d

from psag.contracts import ContractError
from psag.corpus.reader import GT_STORE, CorpusVideo
from psag.depth.reader import DepthStore
from psag.graph.clean import reliable_pixels, robust_cloud
from psag.graph.errors import GraphError
from psag.graph.tracks import drop_below_support, join_broken_tracks
from psag.perception.reader import PerceptStore


@dataclass
class Observation:
    video: str
    times: np.ndarray                       # (T,) s
    names: dict[int, str]                   # mask id -> object name (0 = background, not listed)
    clouds: list[dict[str, np.ndarray]]     # per frame: name -> (n,3) world points
    K: np.ndarray                           # (T,3,3)
    world_from_camera: np.ndarray           # (T,4,4)
    instance: np.ndarray                    # (T,H,W) mask ids, for pictures
    anchored: bool = False                  # world is z-up with the table at z = 0 (perceived input, anchored)
    depth_scale: np.ndarray | None = None   # (T,) per-frame scale the anchoring divided the depth by
    z_up: bool = False                      # the world's z is up (ground truth's world, an anchored one)
    categories: dict[str, str] | None = None  # object name -> detected category where the name is not it

    def category(self, name: str) -> str:
        """The category the detector gave an object ('cucumber_4' -> 'cucumber'; a piece 'cucumber.2' its body's)."""
        body = name.split(".")[0]
        return (self.categories or {}).get(body) or base_name(body)

    @property
    def n_frames(self) -> int:
        return len(self.times)


def backproject(depth: np.ndarray, K: np.ndarray, world_from_camera: np.ndarray) -> np.ndarray:
    """(H,W,3) world points of a z-depth image (OpenCV camera, pixel centres at integer + 0.5)."""
    h, w = depth.shape
    u, v = np.meshgrid(np.arange(w) + 0.5, np.arange(h) + 0.5)
    z = depth
    x = (u - K[0, 2]) / K[0, 0] * z
    y = (v - K[1, 2]) / K[1, 1] * z
    pc = np.stack([x, y, z], axis=-1)
    return pc @ world_from_camera[:3, :3].T + world_from_camera[:3, 3]


def _downsample(points: np.ndarray, voxel: float) -> np.ndarray:
    if len(points) == 0:
        return points
    pcd = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(points.astype(float)))
    return np.asarray(pcd.voxel_down_sample(voxel).points)


def clouds_of_frame(depth: np.ndarray, instance: np.ndarray, K: np.ndarray, world_from_camera: np.ndarray,
                    names: dict[int, str], voxel: float, min_points: int, denoise: bool = False) -> dict[str, np.ndarray]:
    """name -> downsampled world points of every named mask id with at least `min_points` valid pixels.

    ``denoise`` (perceived input): only reliable pixels (off mask borders and depth edges; all its
    pixels for an object too thin to have enough of those), and each cloud without its outliers and
    stray clusters (psag.graph.clean)."""
    P = backproject(depth, K, world_from_camera)
    measured = np.isfinite(depth) & (depth > 0)
    valid = measured & reliable_pixels(depth, instance) if denoise else measured
    out = {}
    for mid, name in names.items():
        sel = valid & (instance == mid)
        if denoise and sel.sum() < min_points:
            # a thin object (a stream of liquid, a blade edge-on) is all border: its mask's pixels, cleaned as a cloud
            sel = measured & (instance == mid)
        if sel.sum() >= min_points:
            pts = _downsample(P[sel], voxel)
            if denoise:
                pts = robust_cloud(pts, voxel)
            if len(pts) >= min(min_points, 4):
                out[name] = pts
    return out


def _labels(attrs: dict, where: str) -> dict[int, str]:
    labels = attrs.get("labels")
    if not isinstance(labels, dict) or not labels:
        raise GraphError(f"{where}: attribute 'labels' (mask id -> object name) missing")
    return {int(k): str(v) for k, v in labels.items() if int(k) != 0}


def track_names(tracks: dict[int, str]) -> dict[int, str]:
    """Unique node ids of perceived tracks: the label, or label_<track> where a label has several tracks."""
    count: dict[str, int] = {}
    for lab in tracks.values():
        count[lab] = count.get(lab, 0) + 1
    return {k: (lab if count[lab] == 1 else f"{lab}_{k}") for k, lab in sorted(tracks.items()) if k != 0}


def _call(read):
    """A corpus reader's answer, its CorpusError as a GraphError."""
    from psag.corpus.errors import CorpusError
    try:
        return read()
    except CorpusError as exc:
        raise GraphError(str(exc)) from None


def _frames(store, name: str, dims=None):
    """A frame array of a reader's store (GroundTruthStore, DepthStore, PerceptStore), errors as GraphError."""
    try:
        return store.frames(name, dims)
    except ContractError as exc:
        raise GraphError(str(exc)) from None


def _read(store, name: str, dims=None):
    """A whole frame array of a reader's store, every chunk checked, errors as GraphError."""
    try:
        return store.array(name, dims)
    except ContractError as exc:
        raise GraphError(str(exc)) from None


def load_observation(video: CorpusVideo, source: str, voxel: float, min_points: int,
                     depth: DepthStore | None = None, percept: PerceptStore | None = None,
                     denoise: bool | None = None, support_label: str | None = "table") -> Observation:
    """The point clouds of one video from the chosen source (a missing or malformed input names itself).

    ``source`` gt reads the corpus video's ground truth (the oracle source), depth reads the depth
    stage's and the perceive stage's outputs (``depth``, ``percept``: their readers).
    ``denoise`` (default: for the depth source) keeps only robust clouds (psag.graph.clean);
    ``support_label``: the perceived track whose plane anchors the depth source (None: not anchored).
    """
    vid = video.id
    times, categories = None, None
    if source == "gt":
        if not video.has_ground_truth:
            raise GraphError(f"video {vid!r}: graph.source 'gt' builds from ground truth, and {video.folder / GT_STORE} "
                             "is missing (a user's video has none; its graph comes from graph.source 'depth')")
        gt = video.ground_truth()
        times = np.asarray(gt.attrs.get("times_s", []), float)
        depth_m = _read(gt, "depth", ("frame", "y", "x"))
        instance = _read(gt, "instance", ("frame", "y", "x"))
        K = _read(gt, "intrinsics")
        T = _read(gt, "world_from_camera")
        names = _labels(gt.attrs, str(gt.path))
        categories = _gt_categories(gt, names)
    elif source == "depth":
        for reader, stage in ((depth, "depth"), (percept, "perceive")):
            if reader is None or not reader.path.is_dir():
                where = reader.path if reader is not None else f"the {stage} stage's output"
                raise GraphError(f"video {vid!r}: graph.source is 'depth' but {where} is missing; run `psag run {stage}`")
        depth_arr = _frames(depth, "depth", ("frame", "y", "x"))
        depth_m = _read(depth, "depth", ("frame", "y", "x"))
        T = _read(depth, "world_from_camera")
        intr = depth_arr.attrs.get("intrinsics") or depth.attrs.get("intrinsics")
        if not intr:
            raise GraphError(f"video {vid!r}: {depth.path}: no intrinsics on 'depth' or the group")
        K = np.tile(np.array([[intr["fx"], 0, intr["cx"]], [0, intr["fy"], intr["cy"]], [0, 0, 1.0]]), (len(depth_m), 1, 1))
        instance = _read(percept, "instance", ("frame", "y", "x"))
        tracks = percept.attrs.get("tracks")
        if not isinstance(tracks, dict) or not tracks:
            raise GraphError(f"video {vid!r}: {percept.path}: attribute 'tracks' (track id -> label) missing")
        tracks = {int(k): str(v) for k, v in tracks.items()}
        fps = percept.attrs.get("fps")
        times = np.arange(len(depth_m)) / float(fps) if fps else None
        n_video = _call(video.frame_count) or len(depth_m)
        if not (len(depth_m) == len(instance) == n_video):
            raise GraphError(f"video {vid!r}: depth.zarr has {len(depth_m)} frames, percept.zarr {len(instance)}, the "
                             f"corpus video {n_video}: the perception outputs are stale; re-run perceive and depth")
    else:
        raise GraphError(f"video {vid!r}: unknown graph.source {source!r} (gt or depth)")
    depth = depth_m
    anchored, scale = False, None
    if source == "depth" and support_label:
        support = [k for k, v in tracks.items() if base_name(v) == support_label]
        if support:
            from psag.graph.anchor import anchor_on_table
            try:
                a = anchor_on_table(depth.astype(float), K.astype(float), T.astype(float), np.isin(instance, support))
            except GraphError as exc:
                raise GraphError(f"video {vid!r}: {exc}") from None
            depth = depth / a.scale[:, None, None].astype(depth.dtype)
            T, anchored, scale = a.world_from_camera, True, a.scale
            # detections under the table plane are background (psag.graph.tracks)
            instance, tracks, _ = drop_below_support(instance, tracks, lambda t: _heights(depth[t], K[t], T[t]),
                                                     set(support))
    if source == "depth":
        # a tracker's broken tracks joined again (psag.graph.tracks), then one node id per track
        instance, tracks = join_broken_tracks(instance, tracks)
        names = track_names(tracks)
    n = len(depth)
    if times is None or len(times) != n:
        times = np.arange(n) / (_call(video.fps) if video.video_path.is_file() else 1.0)
    if not (len(instance) == len(K) == len(T) == n):
        raise GraphError(f"video {vid!r}: depth, masks, intrinsics and camera poses disagree on the frame count "
                         f"({n}, {len(instance)}, {len(K)}, {len(T)})")
    clouds = [clouds_of_frame(depth[f].astype(float), instance[f], K[f].astype(float), T[f].astype(float),
                              names, voxel, min_points, denoise=source == "depth" if denoise is None else denoise)
              for f in range(n)]
    return Observation(vid, times, names, clouds, K.astype(float), T.astype(float), instance, anchored, scale,
                       z_up=source == "gt" or anchored, categories=categories)


def _heights(depth: np.ndarray, K: np.ndarray, world_from_camera: np.ndarray) -> np.ndarray:
    """(H,W) world z of every pixel of a z-depth image, NaN where it has no depth."""
    z = backproject(np.nan_to_num(depth.astype(float)), K.astype(float), world_from_camera.astype(float))[..., 2]
    return np.where(np.isfinite(depth) & (depth > 0), z, np.nan)


def _gt_categories(gt, names: dict[int, str]) -> dict[str, str]:
    """Object name -> its kind from the ground truth's node table ('water' -> 'liquid'): the label an
    oracle detector gives it (the oracle perceive backend labels its detections so)."""
    from psag.contracts import NODES
    if not gt.nodes_path.is_file():
        return {}
    try:
        rows = NODES.read(gt.nodes_path).select(["node", "label"]).to_pylist()
    except ContractError as exc:
        raise GraphError(str(exc)) from None
    wanted = set(names.values())
    return {r["node"]: r["label"] for r in rows if r["node"] in wanted and r["label"]}


def base_name(name: str) -> str:
    """A track's label without its _<track> suffix ('table_5' -> 'table')."""
    stem, _, tail = name.rpartition("_")
    return stem if stem and tail.isdigit() else name
