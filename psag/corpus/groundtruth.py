"""Ground truth per frame: object poses (rigid and deformable, pieces after a cut) and contacts.

Deformable pose (DESIGN.md, graph semantics): centroid and principal axes of the particles, size the
extents along those axes; axes keep their sign from frame to frame. A body's pieces are the
connected components of its particles (psag.sim.observables.components, link radius
`gt.link_cells` lattice spacings); when a piece splits, each part becomes a node `<parent>.<k>`.
Contacts: two objects are in contact when their surfaces come within `gt.contact_threshold_m`;
a rigid surface is its mesh, a material surface the spheres of radius spacing/2 around particles.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import open3d as o3d
from scipy.spatial import cKDTree

import psag.sim as sim

MAX_CONTACT_POINTS = 48


def principal_frame(points: np.ndarray, prev_axes: np.ndarray | None = None):
    """Centroid, axes (3x3, columns, right-handed, by decreasing spread), extents, lower corner along axes."""
    c = points.mean(0)
    if len(points) < 4:
        axes = np.eye(3)
    else:
        w, V = np.linalg.eigh(np.cov((points - c).T))
        axes = V[:, np.argsort(-w)]
    if prev_axes is not None:
        for k in range(3):
            if axes[:, k] @ prev_axes[:, k] < 0:
                axes[:, k] *= -1
    else:
        for k in range(3):                       # first frame: largest component positive
            if axes[np.argmax(np.abs(axes[:, k])), k] < 0:
                axes[:, k] *= -1
    if np.linalg.det(axes) < 0:
        axes[:, 2] *= -1
    proj = (points - c) @ axes
    lo, hi = proj.min(0), proj.max(0)
    return c, axes, hi - lo, lo


@dataclass
class Piece:
    node: str
    parent: str | None
    members: np.ndarray           # indices into the body's particles
    mask_id: int
    axes: np.ndarray | None = None


@dataclass
class PieceTracker:
    """Follows the pieces of one particle body over frames."""
    body: str
    first_id: int                 # mask id of the whole body
    next_id: callable             # allocates mask ids for new pieces
    link_radius: float
    min_fraction: float
    pieces: list[Piece] = field(default_factory=list)
    count: int = 0
    splits: list[tuple[str, str]] = field(default_factory=list)   # (parent, child) made this frame

    def update(self, state: sim.ParticleState) -> tuple[list[Piece], np.ndarray]:
        """This frame's pieces and the mask id of every particle of the body."""
        labels, n = sim.observables.components(state, self.body, self.link_radius, self.min_fraction)
        self.splits = []
        groups = [np.nonzero(labels == k)[0] for k in range(n)]
        if not self.pieces:
            self.pieces = [Piece(self.body, None, np.arange(len(labels)), self.first_id)]
            if n <= 1:
                return self.pieces, np.full(len(labels), self.first_id, np.uint16)
        owner = np.full(len(labels), -1)
        old_ids = np.full(len(labels), self.first_id, np.uint16)
        for i, p in enumerate(self.pieces):
            owner[p.members] = i
            old_ids[p.members] = p.mask_id
        children: dict[int, list[np.ndarray]] = {}
        for g in groups:
            prev = np.bincount(owner[g][owner[g] >= 0], minlength=len(self.pieces))
            children.setdefault(int(np.argmax(prev)) if prev.sum() else 0, []).append(g)
        new = []
        for i, p in enumerate(self.pieces):
            kids = children.get(i, [])
            if len(kids) == 1:
                new.append(Piece(p.node, p.parent, kids[0], p.mask_id, p.axes))
            elif len(kids) > 1:
                for g in kids:
                    self.count += 1
                    name = f"{self.body}.{self.count}"
                    new.append(Piece(name, p.node, g, self.next_id(name)))
                    self.splits.append((p.node, name))
        if new:
            self.pieces = new
        ids = old_ids.copy()                   # crumbs keep the id of the piece they came off
        for p in self.pieces:
            ids[p.members] = p.mask_id
        return self.pieces, ids


@dataclass
class Entity:
    """One object of one frame for contact queries: a posed rigid mesh or a set of particles."""
    name: str
    rigid: bool
    points: np.ndarray            # rigid: surface samples (world); material: particle centres
    lo: np.ndarray
    hi: np.ndarray
    scene: o3d.t.geometry.RaycastingScene | None = None
    radius: float = 0.0           # material: particle sphere radius


def rigid_entity(name: str, mesh: o3d.geometry.TriangleMesh, samples_local: np.ndarray, pose: np.ndarray) -> Entity:
    v = np.asarray(mesh.vertices) @ pose[:3, :3].T + pose[:3, 3]
    scene = o3d.t.geometry.RaycastingScene()
    scene.add_triangles(o3d.core.Tensor(v.astype(np.float32)),
                        o3d.core.Tensor(np.asarray(mesh.triangles).astype(np.uint32)))
    pts = samples_local @ pose[:3, :3].T + pose[:3, 3]
    return Entity(name, True, pts, v.min(0), v.max(0), scene)


def material_entity(name: str, points: np.ndarray, radius: float) -> Entity:
    return Entity(name, False, points, points.min(0) - radius, points.max(0) + radius, radius=radius)


def surface_samples(mesh: o3d.geometry.TriangleMesh, n: int, seed: int) -> np.ndarray:
    o3d.utility.random.seed(int(seed))
    return np.asarray(mesh.sample_points_uniformly(n).points)


def _closest(a: Entity, b: Entity):
    """Per point of a: distance to b's surface, and the closest point on b."""
    if b.rigid:
        q = o3d.core.Tensor(a.points.astype(np.float32))
        res = b.scene.compute_closest_points(q)
        on_b = res["points"].numpy().astype(float)
        d = np.linalg.norm(a.points - on_b, axis=1)
    else:
        d, j = cKDTree(b.points).query(a.points)
        on_b = b.points[j]
        d = d - b.radius
    return d - a.radius, on_b


@dataclass
class Contact:
    src: str
    dst: str
    distance: float
    closest_src: np.ndarray
    closest_dst: np.ndarray
    region_dst: np.ndarray        # (k,3) points of dst within the threshold of src
    normal: np.ndarray | None     # unit, from dst towards src


def contact(a: Entity, b: Entity, threshold: float, near: float) -> Contact | None:
    """The contact record of a pair closer than `near` (None when farther apart)."""
    if np.any(a.lo - near > b.hi) or np.any(b.lo - near > a.hi):
        return None
    da, on_b = _closest(a, b)
    db, on_a = _closest(b, a)
    i, j = int(np.argmin(da)), int(np.argmin(db))
    dist = float(min(da[i], db[j]))
    if dist > near:
        return None
    if da[i] <= db[j]:
        cs, cd = a.points[i], on_b[i]
    else:
        cs, cd = on_a[j], b.points[j]
    region = b.points[db <= threshold]
    if len(region) > MAX_CONTACT_POINTS:
        region = region[np.linspace(0, len(region) - 1, MAX_CONTACT_POINTS).astype(int)]
    n = cs - cd
    norm = np.linalg.norm(n)
    normal = n / norm if norm > 1e-9 else None
    return Contact(a.name, b.name, dist, cs, cd, region, normal)

