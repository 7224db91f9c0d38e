"""A small analytic video for perception and depth tests: a textured ground plane (static) and a
textured card above it that slides along x, seen by a slightly moving camera. Depth, instances,
camera poses and object poses are exact, so every estimate can be checked against them.
"""
from __future__ import annotations

import json
import pathlib
from dataclasses import dataclass

import cv2
import numpy as np
import zarr

from psag.contracts import NODES, atomic_zarr, write_frames
from psag.corpus.calibration import write_calibration

H, W = 60, 80
K = np.array([[70.0, 0.0, 40.0], [0.0, 70.0, 30.0], [0.0, 0.0, 1.0]])
CARD_HEIGHT = 0.08
CARD_HALF = (0.08, 0.06)


def look_at(eye, target) -> np.ndarray:
    """world_from_camera (OpenCV axes) of a camera at eye looking at target, world z up."""
    eye, target = np.asarray(eye, float), np.asarray(target, float)
    z = target - eye
    z /= np.linalg.norm(z)
    x = np.cross(z, [0.0, 0.0, 1.0])
    x /= np.linalg.norm(x)
    y = np.cross(z, x)
    T = np.eye(4)
    T[:3, :3] = np.stack([x, y, z], 1)
    T[:3, 3] = eye
    return T


def texture(x: np.ndarray, y: np.ndarray, phase: float) -> np.ndarray:
    """A rich, smooth texture (DIS needs gradients everywhere) as grey levels in [0, 255]."""
    v = (np.sin(35 * x + phase) * np.cos(29 * y) + 0.6 * np.sin(13 * x - 19 * y + 2 * phase)
         + 0.4 * np.cos(57 * x + 43 * y))
    return 128 + 55 * v


@dataclass
class Scene:
    rgb: np.ndarray              # (T, H, W, 3) uint8
    depth: np.ndarray            # (T, H, W) m
    instance: np.ndarray         # (T, H, W) uint16: 1 ground, 2 card
    world_from_camera: np.ndarray  # (T, 4, 4)
    card_pos: np.ndarray         # (T, 3)


def make_scene(frames: int = 6, card_speed: float = 0.01, shake: float = 0.01, seed: int = 0) -> Scene:
    rng = np.random.default_rng(seed)
    v, u = np.mgrid[0:H, 0:W].astype(float)
    rays_c = np.stack([(u - K[0, 2]) / K[0, 0], (v - K[1, 2]) / K[1, 1], np.ones_like(u)], -1)
    rgb, depth, inst, poses, cards = [], [], [], [], []
    for t in range(frames):
        eye = np.array([0.0, -0.3, 0.3]) + shake * rng.normal(size=3)
        Twc = look_at(eye, [0.0, 0.0, 0.03])
        rays = rays_c @ Twc[:3, :3].T
        card = np.array([-0.03 + card_speed * t, 0.0, CARD_HEIGHT])
        s_ground = -eye[2] / rays[..., 2]
        s_card = (CARD_HEIGHT - eye[2]) / rays[..., 2]
        p_card = eye + s_card[..., None] * rays
        on_card = (np.abs(p_card[..., 0] - card[0]) < CARD_HALF[0]) & (np.abs(p_card[..., 1] - card[1]) < CARD_HALF[1]) & (s_card > 0)
        s = np.where(on_card, s_card, s_ground)
        p = eye + s[..., None] * rays
        grey = np.where(on_card, 255 - texture(p[..., 0] - card[0], p[..., 1] - card[1], 1.0),
                        texture(p[..., 0], p[..., 1], 0.0))
        img = np.stack([grey, 0.8 * grey + 30, 0.6 * grey + 50], -1)
        rgb.append(np.clip(img, 0, 255).astype(np.uint8))
        depth.append((s * rays_c[..., 2]).astype(np.float32))    # z along the optical axis (rays_c z = 1)
        inst.append(np.where(on_card, 2, 1).astype(np.uint16))
        poses.append(Twc)
        cards.append(card)
    return Scene(np.stack(rgb), np.stack(depth), np.stack(inst), np.stack(poses), np.stack(cards))


def write_corpus_video(scene: Scene, video_dir: pathlib.Path, prompt: str = "table. card.", fps: float = 10.0) -> pathlib.Path:
    """The scene as a corpus video folder (psag/corpus/io.py layout): video.mp4, calibration.yaml, prompt.txt,
    gt.zarr, nodes.parquet, meta.json."""
    video_dir = pathlib.Path(video_dir)
    video_dir.mkdir(parents=True, exist_ok=True)
    writer = cv2.VideoWriter(str(video_dir / "video.mp4"), cv2.VideoWriter_fourcc(*"mp4v"), fps, (W, H))
    for f in scene.rgb:
        writer.write(np.ascontiguousarray(f[..., ::-1]))
    writer.release()
    T = len(scene.rgb)
    labels = {"0": "room", "1": "table", "2": "card"}
    with atomic_zarr(video_dir / "gt.zarr", {"labels": labels, "fps": fps}) as g:
        write_frames(g, "depth", scene.depth, ("frame", "y", "x"), "m")
        write_frames(g, "instance", scene.instance, ("frame", "y", "x"), "1")
        write_frames(g, "intrinsics", np.repeat(K[None], T, 0).astype(np.float32), ("frame", "row", "col"), "px")
        write_frames(g, "world_from_camera", scene.world_from_camera.astype(np.float32), ("frame", "row", "col"), "m")
        write_frames(g, "particles", np.full((T, 1, 3), 9.0, np.float32), ("frame", "particle", "xyz"), "m", bodies={})
        write_frames(g, "particle_instance", np.zeros((T, 1), np.uint16), ("frame", "particle"), "1")
    rows = []
    for t in range(T):
        common = dict(frame=t, time=t / fps, quat_world=[1.0, 0, 0, 0], scale=[0.1, 0.1, 0.01])
        rows.append(dict(common, node="table", label="table", role="receptacle", pos_world=[0.0, 0.0, 0.0]))
        rows.append(dict(common, node="card", label="card", role="object", pos_world=scene.card_pos[t].tolist()))
    NODES.write(rows, video_dir / "nodes.parquet")
    write_calibration(video_dir / "calibration.yaml", K, W, H)
    (video_dir / "prompt.txt").write_text(prompt + "\n")
    (video_dir / "meta.json").write_text(json.dumps({"video": video_dir.name, "fps": fps, "frames": T,
                                                     "width": W, "height": H}))
    return video_dir
