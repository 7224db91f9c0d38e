"""Extrinsics of the cell's cameras from the AprilTag board (OpenCV), refined jointly.

Per camera: the tags are detected (cv2.aruco, AprilTag 36h11, AprilTag corner refinement), the
board pose comes from cv2.solvePnP on every detected corner against the known layout (IPPE on
the planar board, then Levenberg-Marquardt). Then one robust least-squares problem over all
cameras at once, the residuals the corners' reprojection errors (soft-L1, so a mislocated corner
weighs little). With one rigid board of known layout the cameras share no unknown, so the joint
problem is each camera's robust refinement solved together; a cross-camera term (depth overlap
between neighbours) is not in it. The cell
frame is the board's placement on the table (`world_from_board`, the cell layout the user
measured once, as the robot's base is known in it).
"""
from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np
from scipy.optimize import least_squares
from scipy.spatial.transform import Rotation

from psag.corpus.cell import BoardLayout
from psag.transfer.errors import TransferError


@dataclass
class Detection:
    ids: np.ndarray               # (n,) tag ids
    image_points: np.ndarray      # (n,4,2) px
    object_points: np.ndarray     # (n,4,3) board frame


@dataclass
class CameraPose:
    camera: int
    world_from_camera: np.ndarray
    tags: int
    rms_px: float                 # reprojection RMS after the joint refinement


def detect(rgb: np.ndarray, board: BoardLayout) -> Detection:
    d = cv2.aruco.getPredefinedDictionary(cv2.aruco.DICT_APRILTAG_36h11)
    p = cv2.aruco.DetectorParameters()
    p.cornerRefinementMethod = cv2.aruco.CORNER_REFINE_APRILTAG
    det = cv2.aruco.ArucoDetector(d, p)
    grey = cv2.cvtColor(rgb, cv2.COLOR_RGB2GRAY)
    corners, ids, _ = det.detectMarkers(grey)
    layout = board.corners()
    keep = [] if ids is None else [k for k, i in enumerate(ids.ravel()) if int(i) in layout]
    if not keep:
        return Detection(np.zeros(0, int), np.zeros((0, 4, 2)), np.zeros((0, 4, 3)))
    ids = ids.ravel()[keep]
    img = np.stack([np.asarray(corners[k], float).reshape(4, 2) for k in keep])
    obj = np.stack([layout[int(i)] for i in ids])
    return Detection(ids.astype(int), img, obj)


def board_pose_pnp(det: Detection, K: np.ndarray) -> np.ndarray:
    """Camera-from-board of one camera's detections (IPPE, then LM refinement)."""
    obj = det.object_points.reshape(-1, 3)
    img = det.image_points.reshape(-1, 2)
    ok, rvec, tvec = cv2.solvePnP(obj, img, K, None, flags=cv2.SOLVEPNP_IPPE)
    if not ok:
        raise TransferError("solvePnP (IPPE) failed")
    rvec, tvec = cv2.solvePnPRefineLM(obj, img, K, None, rvec, tvec)
    T = np.eye(4)
    T[:3, :3] = cv2.Rodrigues(rvec)[0]
    T[:3, 3] = tvec.ravel()
    return T


def _project(K, T_cb, pts):
    pc = pts @ T_cb[:3, :3].T + T_cb[:3, 3]
    return (pc[:, :2] / pc[:, 2:3]) * [K[0, 0], K[1, 1]] + K[:2, 2]


def _pose_vec(T):
    return np.r_[Rotation.from_matrix(T[:3, :3]).as_rotvec(), T[:3, 3]]


def _vec_pose(x):
    T = np.eye(4)
    T[:3, :3] = Rotation.from_rotvec(x[:3]).as_matrix()
    T[:3, 3] = x[3:6]
    return T


def refine_jointly(dets: dict[int, Detection], init: dict[int, np.ndarray], K: np.ndarray,
                   scale_px: float = 0.5) -> dict[int, np.ndarray]:
    """Camera-from-board of every camera after one robust least squares over all cameras' corners."""
    cams = sorted(init)
    x0 = np.concatenate([_pose_vec(init[c]) for c in cams])

    def residuals(x):
        out = []
        for k, c in enumerate(cams):
            T = _vec_pose(x[6 * k:6 * k + 6])
            out.append((_project(K, T, dets[c].object_points.reshape(-1, 3)) - dets[c].image_points.reshape(-1, 2)).ravel())
        return np.concatenate(out)

    res = least_squares(residuals, x0, loss="soft_l1", f_scale=scale_px, method="trf", x_scale="jac")
    return {c: _vec_pose(res.x[6 * k:6 * k + 6]) for k, c in enumerate(cams)}


def calibrate(images: list[np.ndarray], K: np.ndarray, board: BoardLayout, world_from_board: np.ndarray,
              min_tags: int = 2) -> tuple[dict[int, CameraPose], list[str]]:
    """World-from-camera of every camera that sees at least `min_tags` tags; problems, per camera."""
    dets, init, problems = {}, {}, []
    for i, rgb in enumerate(images):
        d = detect(rgb, board)
        if len(d.ids) < min_tags:
            problems.append(f"camera {i}: {len(d.ids)} board tags detected, need {min_tags}")
            continue
        try:
            init[i] = board_pose_pnp(d, K)
        except (TransferError, cv2.error) as exc:
            problems.append(f"camera {i}: {exc}")
            continue
        dets[i] = d
    if not init:
        raise TransferError("calibration: no camera sees the board; " + "; ".join(problems))
    refined = refine_jointly(dets, init, K)
    out = {}
    for c, T_cb in refined.items():
        r = _project(K, T_cb, dets[c].object_points.reshape(-1, 3)) - dets[c].image_points.reshape(-1, 2)
        out[c] = CameraPose(c, world_from_board @ np.linalg.inv(T_cb), len(dets[c].ids),
                            float(np.sqrt(np.mean(np.sum(r * r, 1)))))
    return out, problems


def pose_error(T_est: np.ndarray, T_true: np.ndarray) -> tuple[float, float]:
    """(position error mm, rotation error deg)."""
    dp = float(np.linalg.norm(T_est[:3, 3] - T_true[:3, 3])) * 1e3
    dR = T_est[:3, :3].T @ T_true[:3, :3]
    return dp, float(np.degrees(np.linalg.norm(Rotation.from_matrix(dR).as_rotvec())))
