"""The robot cell's view of a test scene: eight RGB-D cameras on a ring round the table and an
AprilTag calibration board lying on it, rendered through open3d's raycasting like the corpus.

The cell's world frame is the robot station's (psag/robot/scenarios: arms at x = 0, work at
x ~ 0.5, table top at z = 0); the scene's table frame sits at `scene_origin` in it. Only what the
robot does not hold is rendered: the table, the food, the supports and fixtures, the clutter;
hands, tools and the liquid in a held carton belong to the arms.
The depth sensor: noise growing with the square of the range (stereo), 1 mm quantisation, and
holes at depth edges, on dark surfaces and on surfaces seen at grazing angles.
`write_cell` keeps what a user's cell gives (images, intrinsics, the board's layout) in cell.zarr,
the prompt the user types for it (the categories to look for, as for a demonstration video) in
prompt.txt, and the ground truth (extrinsics, object poses and sizes) apart in cell_gt.json;
`CellView` reads them, and only evaluation calls its `ground_truth()`.
"""
from __future__ import annotations

import json
import pathlib
from dataclasses import asdict, dataclass, field

import cv2
import numpy as np
import open3d as o3d
from scipy.ndimage import maximum_filter, minimum_filter

from psag.corpus import meshes as M
from psag.corpus.camera import Camera, intrinsics
from psag.corpus.errors import CorpusError
from psag.corpus.prompt import PROMPT_FILE, SUPPORT, check_prompt, format_prompt, read_prompt, write_prompt
from psag.corpus.render import AMBIENT, DIFFUSE, Frame, render, rigid_instance
from psag.corpus.scene import SceneSpec, build_objects
from psag.geometry import look_at, pose_matrix, quat_euler_deg
from psag.corpus.world import room_meshes

DICTIONARY = cv2.aruco.DICT_APRILTAG_36h11
BOARD = "calibration_board"


@dataclass(frozen=True)
class BoardLayout:
    """An AprilTag 36h11 grid (OpenCV GridBoard): what the user printed and measured."""
    cols: int = 5
    rows: int = 3
    tag_m: float = 0.05
    gap_m: float = 0.01
    first_id: int = 0

    @property
    def size(self) -> tuple[float, float]:
        return (self.cols * self.tag_m + (self.cols - 1) * self.gap_m,
                self.rows * self.tag_m + (self.rows - 1) * self.gap_m)

    def cv_board(self):
        d = cv2.aruco.getPredefinedDictionary(DICTIONARY)
        ids = np.arange(self.first_id, self.first_id + self.cols * self.rows, dtype=np.int32)
        return cv2.aruco.GridBoard((self.cols, self.rows), self.tag_m, self.gap_m, d, ids)

    def corners(self) -> dict[int, np.ndarray]:
        """Tag id -> its four corners (4,3) in the board frame (x along columns, y along rows, z into the board)."""
        b = self.cv_board()
        return {int(i): np.asarray(c, float) for i, c in zip(b.getIds().ravel(), b.getObjPoints())}


@dataclass(frozen=True)
class DepthNoise:
    sigma_m: float = 0.0008          # at zero range
    sigma_per_m2: float = 0.0025     # grows with range^2 (stereo disparity)
    quantum_m: float = 0.001         # depth unit
    edge_jump_m: float = 0.02        # a pixel next to a jump larger than this is a hole (edge band)
    edge_drop: float = 0.7           # ... with this probability
    dark_luminance: float = 0.1      # albedo-lit luminance below which the pattern is lost
    grazing_deg: float = 78.0        # incidence angle beyond which no depth comes back
    dropout: float = 0.005           # random holes


@dataclass(frozen=True)
class CellConfig:
    cameras: int = 8
    width: int = 640                 # a D435 depth mode
    height: int = 480
    hfov_deg: float = 69.0
    ring_radius_m: float = 0.55
    ring_height_m: float = 0.5
    target_z_m: float = 0.04
    jitter_m: float = 0.02           # mounting error of each camera round its nominal ring pose
    jitter_deg: float = 2.0
    scene_origin: tuple[float, float, float] = (0.5, 0.0, 0.0)   # the scene's table frame in the cell (robot) frame
    board_pos: tuple[float, float] = (0.0, -0.25)        # board grid centre on the table, scene frame (m)
    board_yaw_deg: float = 3.0
    board_margin_m: float = 0.012
    texture_px_per_m: float = 2000.0
    supersample: int = 3             # sub-pixel samples per axis on the board's print
    rgb_noise: float = 2.0           # colour noise std (0-255)
    board: BoardLayout = BoardLayout()
    noise: DepthNoise = DepthNoise()
    seed: int = 0


@dataclass
class CellRender:
    scene: str
    task: str
    K: np.ndarray                    # (3,3) shared by the cameras
    world_from_board: np.ndarray     # where the board was laid in the cell (the cell layout, measured once)
    rgb: np.ndarray                  # (C,H,W,3) uint8
    depth: np.ndarray                # (C,H,W) float32 m, 0 = no depth
    board: BoardLayout
    truth: dict = field(default_factory=dict)   # extrinsics and objects: evaluation only
    prompt: str = ""                 # what the user types for the cell: the categories to look for


def ring_cameras(cfg: CellConfig) -> list[Camera]:
    """Cameras evenly on a ring round the scene centre, looking at it, each mounted a little off."""
    rng = np.random.default_rng([cfg.seed, 11])
    K = intrinsics(cfg.width, cfg.height, cfg.hfov_deg)
    c = np.asarray(cfg.scene_origin, float)
    cams = []
    for k in range(cfg.cameras):
        a = 2 * np.pi * (k + 0.5) / cfg.cameras
        eye = c + [cfg.ring_radius_m * np.cos(a), cfg.ring_radius_m * np.sin(a), cfg.ring_height_m]
        eye = eye + rng.normal(0, cfg.jitter_m / np.sqrt(3), 3)
        T = look_at(eye, c + [0, 0, cfg.target_z_m])
        from scipy.spatial.transform import Rotation
        T[:3, :3] = T[:3, :3] @ Rotation.from_rotvec(np.radians(cfg.jitter_deg) / np.sqrt(3) * rng.normal(size=3)).as_matrix()
        cams.append(Camera(K, cfg.width, cfg.height, T))
    return cams


def board_pose(cfg: CellConfig) -> np.ndarray:
    """Cell-from-board: the print face up, board x along the grid's columns, z into the table."""
    w, h = cfg.board.size
    yaw = np.radians(cfg.board_yaw_deg)
    R = np.array([[np.cos(yaw), -np.sin(yaw), 0], [np.sin(yaw), np.cos(yaw), 0], [0, 0, 1.0]])
    R = R @ np.diag([1.0, -1.0, -1.0])           # grid rows run towards -y; z points down
    centre = np.asarray(cfg.scene_origin, float) + [cfg.board_pos[0], cfg.board_pos[1], BOARD_THICKNESS]
    T = np.eye(4)
    T[:3, :3] = R
    T[:3, 3] = centre - R @ np.array([w / 2, h / 2, 0.0])
    return T


BOARD_THICKNESS = 0.003


def board_texture(cfg: CellConfig) -> np.ndarray:
    """The printed grid, grey levels in [0, 1], one pixel per 1/texture_px_per_m."""
    w, h = cfg.board.size
    px = (int(round(w * cfg.texture_px_per_m)), int(round(h * cfg.texture_px_per_m)))
    return cfg.board.cv_board().generateImage(px, marginSize=0, borderBits=1).astype(np.float32) / 255.0


# what the cell's cameras see of a scene spec: the arms hold tools (and what they carry)
_HELD_PHYSICS = ("tool",)


def _visible(spec: SceneSpec) -> list:
    held = {o.name for o in spec.objects if o.physics in _HELD_PHYSICS}
    return [o for o in spec.objects if o.kind != "hand" and o.name not in held and o.fills not in held]


def cell_prompt(spec: SceneSpec) -> str:
    """The categories a person would type for the cell (the spec's `prompt` if set), by the rule of a
    demonstration's prompt (SceneSpec.detection_prompt) over what the cell's cameras see: the objects
    the task involves and the work surface; not what the arms hold, no distractor."""
    if spec.prompt:
        return spec.prompt
    labels = []
    for o in _visible(spec):
        label = o.label or o.kind
        if (o.role != "other" or label == SUPPORT) and label not in labels:
            labels.append(label)
    return format_prompt(labels)


def render_cell(spec: SceneSpec, cfg: CellConfig, seed: int = 0) -> CellRender:
    geometry = build_objects(spec, seed)
    X = np.eye(4)
    X[:3, 3] = cfg.scene_origin
    rigid, truth_objects, ids = [], {}, {}
    for o in _visible(spec):
        g = geometry[o.name]
        T = X @ o.pose
        ids[o.name] = len(ids) + 1
        color = g.color if o.color is None else o.color
        rigid.append(rigid_instance(ids[o.name], g.mesh, color, g.texture, T))
        v = np.asarray(g.mesh.vertices)
        truth_objects[o.name] = dict(kind=o.kind, role=o.role, physics=o.physics, world_from_object=T.tolist(),
                                     bbox_lo=v.min(0).tolist(), bbox_hi=v.max(0).tolist(),
                                     centroid_object=v.mean(0).tolist(), instance=ids[o.name])
    w, h = cfg.board.size
    m = cfg.board_margin_m
    Tb = board_pose(cfg)
    # the board's box in its own frame (z into the table): print face at z = 0
    board_mesh = M.box((w / 2 + m, h / 2 + m, BOARD_THICKNESS / 2), (w / 2, h / 2, BOARD_THICKNESS / 2))
    ids[BOARD] = len(ids) + 1
    rigid.append(rigid_instance(ids[BOARD], board_mesh, (0.95, 0.95, 0.95), "plain", Tb))
    for k, (mesh, color, tex) in enumerate(room_meshes(spec)):
        rigid.append(rigid_instance(0, mesh, color, tex, X))
    tex = board_texture(cfg)
    cams = ring_cameras(cfg)
    rgb, depth = [], []
    for i, cam in enumerate(cams):
        f = render(cam, rigid, None, spec.light)
        rng = np.random.default_rng([cfg.seed, seed, 23, i])
        img = _print_board(f, cam, Tb, tex, cfg, ids[BOARD], spec.light)
        img = np.clip(img + rng.normal(0, cfg.rgb_noise, img.shape), 0, 255).astype(np.uint8)
        rgb.append(img)
        depth.append(sensor_depth(f, cam, img, cfg.noise, rng))
    truth = dict(world_from_camera=[c.world_from_camera.tolist() for c in cams], world_from_board=Tb.tolist(),
                 scene_origin=list(cfg.scene_origin), objects=truth_objects)
    return CellRender(spec.name, spec.task, cams[0].K, Tb, np.stack(rgb), np.stack(depth).astype(np.float32), cfg.board, truth,
                      cell_prompt(spec))


def _print_board(f: Frame, cam: Camera, Tb: np.ndarray, tex: np.ndarray, cfg: CellConfig, board_id: int,
                 light_dir) -> np.ndarray:
    """The rendered image with the board's print on its face: each face pixel averages
    supersample^2 rays cut analytically with the face plane (the print's edges are not aliased)."""
    img = f.rgb.astype(np.float32)
    n_up = Tb[:3, 2] * -1                                  # face normal (board z points into the table)
    sel = (f.instance == board_id) & (f.normal @ n_up > 0.9)
    if not sel.any():
        return img
    v, u = np.nonzero(sel)
    s = cfg.supersample
    off = (np.arange(s) + 0.5) / s
    du, dv = np.meshgrid(off, off)
    uu = u[:, None] + du.ravel()[None]
    vv = v[:, None] + dv.ravel()[None]
    d = np.stack([(uu - cam.K[0, 2]) / cam.K[0, 0], (vv - cam.K[1, 2]) / cam.K[1, 1], np.ones_like(uu)], -1)
    Tcb = np.linalg.inv(Tb) @ cam.world_from_camera          # board from camera
    db = d @ Tcb[:3, :3].T
    ob = Tcb[:3, 3]
    t = -ob[2] / db[..., 2]
    p = ob + db * t[..., None]                             # points on the print face, board frame
    col = p[..., 0] * cfg.texture_px_per_m
    row = p[..., 1] * cfg.texture_px_per_m
    inside = (col >= 0) & (row >= 0) & (col < tex.shape[1]) & (row < tex.shape[0])
    grey = np.ones_like(col)
    grey[inside] = tex[row[inside].astype(int), col[inside].astype(int)]
    albedo = 0.05 + 0.9 * grey.mean(1)                     # matte print: black ink is not perfectly black
    light = -np.asarray(light_dir, float)
    light /= np.linalg.norm(light)
    lam = np.clip(f.normal[v, u] @ light, 0, 1)
    img[v, u] = (albedo * (AMBIENT + DIFFUSE * lam) * 255.0)[:, None]
    return img


def sensor_depth(f: Frame, cam: Camera, rgb: np.ndarray, n: DepthNoise, rng: np.random.Generator) -> np.ndarray:
    """A stereo depth sensor's image of the true depth: range-dependent noise, quantisation, holes."""
    z = f.depth.astype(np.float64)
    ok = z > 0
    # depth edges: a pixel whose 3x3 neighbourhood spans a jump
    span = maximum_filter(z, 3) - minimum_filter(np.where(ok, z, np.inf), 3)
    edge = (span > n.edge_jump_m) & (rng.random(z.shape) < n.edge_drop)
    lum = rgb.astype(np.float64).mean(-1) / 255.0
    dark = lum < n.dark_luminance
    u, v = np.meshgrid(np.arange(cam.width) + 0.5, np.arange(cam.height) + 0.5)
    ray = np.stack([(u - cam.K[0, 2]) / cam.K[0, 0], (v - cam.K[1, 2]) / cam.K[1, 1], np.ones_like(u)], -1)
    ray_w = ray @ cam.world_from_camera[:3, :3].T
    ray_w /= np.linalg.norm(ray_w, axis=-1, keepdims=True)
    cos_inc = np.abs(np.sum(ray_w * f.normal, -1))
    grazing = cos_inc < np.cos(np.radians(n.grazing_deg))
    drop = rng.random(z.shape) < n.dropout
    noisy = z + rng.normal(0, 1, z.shape) * (n.sigma_m + n.sigma_per_m2 * z * z)
    noisy = np.round(noisy / n.quantum_m) * n.quantum_m
    return np.where(ok & ~edge & ~dark & ~grazing & ~drop, noisy, 0.0).astype(np.float32)


# ---- files: what the cell gives (cell.zarr) and the ground truth apart (cell_gt.json) ----

def write_cell(r: CellRender, folder: pathlib.Path) -> dict[str, pathlib.Path]:
    import zarr

    folder = pathlib.Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    path = folder / "cell.zarr"
    g = zarr.open_group(str(path), mode="w")
    C, H, W = r.depth.shape
    comp = zarr.codecs.BloscCodec(cname="zstd", clevel=3)
    g.create_array("rgb", shape=r.rgb.shape, chunks=(1, H, W, 3), dtype="uint8", compressors=comp,
                   dimension_names=("camera", "y", "x", "channel"))[...] = r.rgb
    d = g.create_array("depth", shape=r.depth.shape, chunks=(1, H, W), dtype="float32", compressors=comp,
                       dimension_names=("camera", "y", "x"))
    d[...] = r.depth
    d.attrs.update(units="m", invalid=0.0)
    g.attrs.update(scene=r.scene, task=r.task, K=np.asarray(r.K).tolist(), width=W, height=H, cameras=C,
                   board=asdict(r.board), world_from_board=np.asarray(r.world_from_board).tolist(), board_dictionary="DICT_APRILTAG_36h11",
                   frames="OpenCV cameras (x right, y down, z forward); depth is z along the optical axis")
    gt = folder / "cell_gt.json"
    tmp = gt.with_suffix(".tmp")
    tmp.write_text(json.dumps(r.truth, indent=1, sort_keys=True))
    tmp.replace(gt)
    out = {"cell": path, "cell_gt": gt}
    if r.prompt:
        out["prompt"] = write_prompt(folder / PROMPT_FILE, check_prompt(r.prompt, f"cell {r.scene}", need_hand=False))
    else:
        (folder / PROMPT_FILE).unlink(missing_ok=True)
    return out


@dataclass(frozen=True)
class CellTruth:
    world_from_camera: np.ndarray          # (C,4,4)
    world_from_board: np.ndarray
    objects: dict                          # name -> kind, role, world_from_object, bbox_lo/hi, centroid_object


class CellView:
    """A written cell view: images, intrinsics and board layout; ground truth behind ground_truth()."""

    def __init__(self, folder):
        import zarr

        self.folder = pathlib.Path(folder)
        path = self.folder / "cell.zarr"
        if not path.is_dir():
            raise CorpusError(f"cell view {self.folder}: no cell.zarr (render the cell first)")
        self._g = zarr.open_group(str(path), mode="r")
        a = dict(self._g.attrs)
        for key in ("K", "cameras", "board", "world_from_board", "scene", "task"):
            if key not in a:
                raise CorpusError(f"cell view {path}: attribute {key!r} missing")
        self.scene, self.task = a["scene"], a["task"]
        self.K = np.asarray(a["K"], float)
        self.n_cameras = int(a["cameras"])
        self.size = (int(a["width"]), int(a["height"]))
        self.board = BoardLayout(**a["board"])
        self.world_from_board = np.asarray(a["world_from_board"], float)

    @property
    def prompt(self) -> str:
        """The user's prompt for the cell (prompt.txt), e.g. 'table. board. dough.'; '' where none was given."""
        path = self.folder / PROMPT_FILE
        return read_prompt(path) if path.is_file() else ""

    def rgb(self, i: int) -> np.ndarray:
        return self._g["rgb"][i]

    def depth(self, i: int) -> np.ndarray:
        return self._g["depth"][i]

    @property
    def has_ground_truth(self) -> bool:
        return (self.folder / "cell_gt.json").is_file()

    def ground_truth(self) -> CellTruth:
        """Evaluation only: the true extrinsics and objects."""
        d = json.loads((self.folder / "cell_gt.json").read_text())
        return CellTruth(np.asarray(d["world_from_camera"], float), np.asarray(d["world_from_board"], float),
                         d["objects"])
