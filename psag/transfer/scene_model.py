"""The test scene as fitted objects: fused multi-camera cloud, segmentation, per-object fit.

The eight depth images are deprojected with the calibrated extrinsics and fused into one cloud
(cropped to the cell's workspace, voxel-downsampled). Segmentation is geometric, no mask from
anywhere: the table is the dominant plane (open3d RANSAC), what lies within `table_clearance_m`
of it goes (the calibration board too); the rest is clustered (open3d DBSCAN); a cluster holding
a large horizontal plane is a support with things on it (the cutting board) and is split at that
plane. Each cluster gets its category from the graph stage's shape retrieval, among the categories
the cell's prompt names where it names any (the user's words for the cell, as for a video: without
them a dough may come out a pizza), and is fitted as the graph stage fits a node (psag.graph.fit): a rigid category as its retrieved shape scaled to
the cluster's extents, oriented box candidates refined by ICP, in the category's frame; a
deformable one by its centroid and principal axes. Everything is at real size, in the cell frame.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import open3d as o3d

from psag.graph.fit import fit_rigid, principal_pose, scaled_model
from psag.graph.points import backproject
from psag.transfer.errors import TransferError


@dataclass(frozen=True)
class SegmentConfig:
    workspace_lo: tuple[float, float, float] = (0.05, -0.35, -0.05)   # the cell's work volume (cell frame, m)
    workspace_hi: tuple[float, float, float] = (0.95, 0.35, 0.45)
    voxel_m: float = 0.003
    table_clearance_m: float = 0.007              # above the table plane: the board's print is 3 mm thick
    plane_distance_m: float = 0.004               # RANSAC inlier band
    cluster_eps_m: float = 0.012
    cluster_min_points: int = 8
    min_object_points: int = 60
    support_min_fraction: float = 0.3             # a cluster whose top plane holds this share is a support ...
    support_min_extent_m: float = 0.12            # ... and spans this much
    support_clearance_m: float = 0.007            # what stands this far above a support's plane is on it
    rest_gap_m: float = 0.025                     # a cluster whose lowest point is this near a plane rests on it
                                                  # (a ball on a board shows nothing below ~0.35 r from 40 deg up)
    base_ring_m: float = 0.006                    # its lowest points within this of its bottom are dropped onto it
    trim_quantile: float = 0.01                   # extents from the [q, 1 - q] quantiles along the principal axes
    icp_max_distance_m: float = 0.01
    icp_iterations: int = 40
    fit_points: int = 1500
    seed: int = 0


@dataclass
class FittedObject:
    id: str                       # <category>_<k>, k by decreasing point count within the category
    category: str
    deformable: bool
    similarity: float
    points: np.ndarray            # (n,3) its cluster, cell frame
    T: np.ndarray                 # cell from the object's frame (category frame, or principal axes)
    model: np.ndarray             # (m,3) fitted shape in the object's frame (deformable: its points)
    residual: float = float("nan")   # ICP mean residual (rigid)

    @property
    def box(self) -> tuple[np.ndarray, np.ndarray]:
        """(lo, hi) of the model in the object's frame: its real-size box, what NUNOCS normalises by."""
        return self.model.min(0), self.model.max(0)

    @property
    def extents(self) -> np.ndarray:
        lo, hi = self.box
        return hi - lo


@dataclass
class SceneModel:
    cloud: np.ndarray             # (N,3) fused, cropped, downsampled
    colors: np.ndarray            # (N,3) in [0, 1]
    table_plane: np.ndarray       # (4,) a x + b y + c z + d = 0, normal up
    objects: list[FittedObject] = field(default_factory=list)
    categories: tuple[str, ...] | None = None    # those the objects could take (the prompt's); None: the library's

    def find(self, category: str) -> list[FittedObject]:
        return sorted((o for o in self.objects if o.category == category), key=lambda o: -o.similarity)


def fuse(depths: list[np.ndarray], rgbs: list[np.ndarray], K: np.ndarray, world_from_camera: dict[int, np.ndarray],
         cfg: SegmentConfig) -> tuple[np.ndarray, np.ndarray]:
    """One cloud (points, colours) of every calibrated camera's valid depth, cropped and downsampled."""
    pts, cols = [], []
    for c, T in sorted(world_from_camera.items()):
        d = depths[c]
        ok = d > 0
        P = backproject(d.astype(float), K, T)
        pts.append(P[ok])
        cols.append(rgbs[c][ok].astype(float) / 255.0)
    P, C = np.concatenate(pts), np.concatenate(cols)
    lo, hi = np.asarray(cfg.workspace_lo), np.asarray(cfg.workspace_hi)
    inside = np.all((P >= lo) & (P <= hi), axis=1)
    pcd = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(P[inside]))
    pcd.colors = o3d.utility.Vector3dVector(C[inside])
    pcd = pcd.voxel_down_sample(cfg.voxel_m)
    pcd, _ = pcd.remove_statistical_outlier(16, 2.5)
    return np.asarray(pcd.points).copy(), np.asarray(pcd.colors).copy()


def _plane(points: np.ndarray, dist: float, seed: int) -> tuple[np.ndarray, np.ndarray]:
    o3d.utility.random.seed(seed)
    pcd = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(points))
    plane, inl = pcd.segment_plane(dist, 3, 500)
    plane = np.asarray(plane, float)
    if plane[2] < 0:
        plane = -plane
    return plane / np.linalg.norm(plane[:3]), np.asarray(inl, int)


def _clusters(points: np.ndarray, cfg: SegmentConfig) -> list[np.ndarray]:
    if len(points) < cfg.cluster_min_points:
        return []
    pcd = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(points))
    lab = np.asarray(pcd.cluster_dbscan(cfg.cluster_eps_m, cfg.cluster_min_points))
    out = [points[lab == k] for k in range(lab.max() + 1)]
    return sorted((c for c in out if len(c) >= cfg.min_object_points), key=len, reverse=True)


def split_supports(cluster: np.ndarray, cfg: SegmentConfig, planes: list | None = None) -> list[np.ndarray]:
    """A cluster with a large horizontal plane near its bottom: the support, and what stands on it
    (the support's plane is appended to `planes`)."""
    if len(cluster) < 3 * cfg.min_object_points:
        return [cluster]
    plane, inl = _plane(cluster, cfg.plane_distance_m, cfg.seed)
    flat = plane[2] > 0.97
    if not flat or len(inl) < cfg.support_min_fraction * len(cluster):
        return [cluster]
    ext = np.ptp(cluster[inl][:, :2], axis=0)
    if ext.min() < cfg.support_min_extent_m:
        return [cluster]
    h = cluster @ plane[:3] + plane[3]
    above = h > cfg.support_clearance_m
    band = (h > cfg.plane_distance_m) & ~above
    if planes is not None:
        planes.append(plane)
    rest = [p for r in _clusters(cluster[above], cfg) for p in split_supports(r, cfg, planes)]
    rest = grow_down(rest, cluster[band], cfg.voxel_m * 1.5)
    taken = np.zeros(len(cluster), bool)
    if rest:
        from scipy.spatial import cKDTree
        d, _ = cKDTree(np.concatenate(rest)).query(cluster)
        taken = d == 0
    return [cluster[~above & ~taken]] + rest


def segment(cloud: np.ndarray, cfg: SegmentConfig, planes: list | None = None) -> tuple[np.ndarray, list[np.ndarray]]:
    """Table plane and the object clusters above it (the supports' planes are appended to `planes`)."""
    if len(cloud) < 100:
        raise TransferError(f"segmentation: the fused cloud holds {len(cloud)} points in the workspace")
    plane, _ = _plane(cloud, cfg.plane_distance_m, cfg.seed)
    if plane[2] < 0.95:
        raise TransferError(f"segmentation: the dominant plane (normal {np.round(plane[:3], 3).tolist()}) is not the table")
    h = cloud @ plane[:3] + plane[3]
    objects = cloud[h > cfg.table_clearance_m]
    clusters = [p for c in _clusters(objects, cfg) for p in split_supports(c, cfg, planes)]
    band = cloud[(h > cfg.plane_distance_m) & (h <= cfg.table_clearance_m)]
    return plane, grow_down(clusters, band, cfg.voxel_m * 1.5)


def grow_down(clusters: list[np.ndarray], band: np.ndarray, radius: float, passes: int = 4) -> list[np.ndarray]:
    """Give each cluster back its foot: the points of the band just above the table that connect
    to it (within `radius`, a few passes), so a box standing on the table keeps its full height."""
    from scipy.spatial import cKDTree

    if len(band) == 0 or not clusters:
        return clusters
    owner = np.full(len(band), -1)
    tree = cKDTree(band)
    fronts = list(clusters)
    for _ in range(passes):
        grew = False
        for k, front in enumerate(fronts):
            if len(front) == 0:
                continue
            idx = np.unique(np.concatenate([np.asarray(i, int) for i in tree.query_ball_point(front, radius)] + [np.zeros(0, int)]))
            idx = idx[owner[idx] < 0]
            owner[idx] = k
            fronts[k] = band[idx]
            grew |= len(idx) > 0
        if not grew:
            break
    return [np.concatenate([c, band[owner == k]]) for k, c in enumerate(clusters)]


def _thin(points: np.ndarray, n: int) -> np.ndarray:
    return points if len(points) <= n else points[np.linspace(0, len(points) - 1, n).astype(int)]


def resting_plane(points: np.ndarray, planes: list[np.ndarray], gap: float) -> np.ndarray | None:
    """The highest of the planes that the cluster's lowest point lies just above (within `gap`)."""
    best, best_off = None, -np.inf
    for pl in planes:
        h = float((points @ pl[:3] + pl[3]).min())
        if -0.002 <= h < gap and -pl[3] > best_off:
            best, best_off = pl, -pl[3]
    return best


def with_base(points: np.ndarray, plane: np.ndarray | None, ring_m: float) -> np.ndarray:
    """The cluster and, for a body resting on `plane`, its lowest ring of points dropped onto the
    plane: what rests on a support reaches down to it, though no camera sees its underside."""
    if plane is None:
        return points
    h = points @ plane[:3] + plane[3]
    ring = points[h < h.min() + ring_m]
    return np.concatenate([points, ring - np.outer(ring @ plane[:3] + plane[3], plane[:3])])


def trimmed(points: np.ndarray, q: float) -> np.ndarray:
    """The points inside the [q, 1 - q] quantile box along their principal axes (sensor noise out of the extents)."""
    c, A, _, _ = principal_pose(points)
    local = (points - c) @ A
    lo, hi = np.quantile(local, q, axis=0), np.quantile(local, 1 - q, axis=0)
    return points[np.all((local >= lo) & (local <= hi), axis=1)]


def fit_object(points: np.ndarray, retriever, cfg: SegmentConfig, rest: np.ndarray | None = None,
               categories=None) -> FittedObject:
    """The cluster's category (shape retrieval, among `categories` if given) and its pose and real size,
    as the graph stage fits a node; its extents from the trimmed cluster with its base on the plane it rests on."""
    r = retriever.retrieve([points], categories=categories)
    full = trimmed(with_base(points, rest, cfg.base_ring_m), cfg.trim_quantile)
    if r.deformable:
        c, axes, ext, lo = principal_pose(full)
        T = np.eye(4)
        T[:3, :3], T[:3, 3] = axes, c
        return FittedObject("", r.category, True, r.similarity, points, T, (full - c) @ axes)
    seen = principal_pose(full)[2]
    model = scaled_model(r.points, seen)
    fit = fit_rigid(_thin(points, cfg.fit_points), model, None, cfg.icp_max_distance_m, cfg.icp_iterations)
    return FittedObject("", r.category, False, r.similarity, points, fit.T, model, fit.residual)


def prompted_categories(prompt: str, library_categories) -> tuple[str, ...] | None:
    """The library's categories the prompt names (in its order); None for no prompt (the whole library).
    A prompt naming none of them is an error: no cluster could be given a category."""
    if not prompt:
        return None
    from psag.corpus.prompt import parse_prompt

    known = set(library_categories)
    cats = tuple(c for c in parse_prompt(prompt) if c in known)
    if not cats:
        raise TransferError(f"scene model: the cell's prompt {prompt!r} names no category of the shape library "
                            f"({', '.join(sorted(known))})")
    return cats


def build_scene_model(depths, rgbs, K, world_from_camera, retriever, cfg: SegmentConfig,
                      categories=None) -> SceneModel:
    """`categories`: those the clusters may take (prompted_categories); None: any of the library's."""
    cloud, colors = fuse(depths, rgbs, K, world_from_camera, cfg)
    supports: list[np.ndarray] = []
    plane, clusters = segment(cloud, cfg, supports)
    objs = [fit_object(c, retriever, cfg, resting_plane(c, [plane] + supports, cfg.rest_gap_m), categories)
            for c in clusters]
    count: dict[str, int] = {}
    for o in objs:                       # clusters come largest first
        count[o.category] = count.get(o.category, 0) + 1
        o.id = f"{o.category}_{count[o.category]}"
    return SceneModel(cloud, colors, plane, objs, None if categories is None else tuple(categories))
