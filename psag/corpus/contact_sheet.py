"""A contact sheet per video: a few frames as RGB, instance masks and depth, with labels."""
from __future__ import annotations

import pathlib

import cv2
import numpy as np

from psag.contracts import atomic_path


def _mask_colors(n: int) -> np.ndarray:
    rng = np.random.default_rng(3)
    c = rng.integers(40, 255, (max(n, 1) + 1, 3)).astype(np.uint8)
    c[0] = (30, 30, 30)
    return c


def contact_sheet(rgb: list[np.ndarray], instance: list[np.ndarray], depth: list[np.ndarray],
                  labels: dict[int, str], n: int, title: str) -> np.ndarray:
    """Rows of frames (RGB | masks | depth) for n frames spread over the clip."""
    idx = np.linspace(0, len(rgb) - 1, min(n, len(rgb))).round().astype(int)
    colors = _mask_colors(max(labels) if labels else 1)
    # scale depth over the near part of the view (the scene, not the far walls)
    valid = np.concatenate([d[d > 0] for d in depth])
    dmin, dmax = float(np.percentile(valid, 1)), float(np.percentile(valid, 60))
    rows = []
    for i in idx:
        m = colors[np.minimum(instance[i], len(colors) - 1)]
        d = np.clip((depth[i] - dmin) / max(dmax - dmin, 1e-6), 0, 1)
        dv = cv2.applyColorMap((255 * (1 - d)).astype(np.uint8), cv2.COLORMAP_VIRIDIS)[..., ::-1]
        row = np.concatenate([rgb[i], m, dv], axis=1).copy()
        cv2.putText(row, f"frame {i}", (4, 12), cv2.FONT_HERSHEY_SIMPLEX, 0.35, (255, 255, 255), 1, cv2.LINE_AA)
        # name each visible instance at its mask's centre
        for k in np.unique(instance[i]):
            if k == 0 or int(k) not in labels:
                continue
            ys, xs = np.nonzero(instance[i] == k)
            if len(xs) < 30:
                continue
            org = (int(xs.mean()) + rgb[i].shape[1], int(ys.mean()))
            cv2.putText(row, labels[int(k)], org, cv2.FONT_HERSHEY_SIMPLEX, 0.3, (255, 255, 255), 1, cv2.LINE_AA)
        rows.append(row)
    sheet = np.concatenate(rows, axis=0)
    head = np.full((18, sheet.shape[1], 3), 20, np.uint8)
    cv2.putText(head, f"{title}  |  RGB  |  instance masks  |  depth {dmin:.2f} m (bright) to {dmax:.2f} m",
                (4, 13), cv2.FONT_HERSHEY_SIMPLEX, 0.38, (230, 230, 230), 1, cv2.LINE_AA)
    return np.concatenate([head, sheet], axis=0)


def write_png(path: pathlib.Path, image_rgb: np.ndarray) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    ok, buf = cv2.imencode(".png", image_rgb[..., ::-1])
    if not ok:
        raise RuntimeError(f"could not encode {path}")
    with atomic_path(path) as tmp:
        tmp.write_bytes(buf.tobytes())
