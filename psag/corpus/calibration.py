"""The camera calibration beside a video (calibration.yaml): what a calibrated camera comes with.

    width: 320            # image size the intrinsics belong to (px)
    height: 240
    K:                    # 3x3 pinhole intrinsics, OpenCV convention (pixel centres at integer + 0.5)
    - [277.1, 0.0, 160.0]
    - [0.0, 277.1, 120.0]
    - [0.0, 0.0, 1.0]

`fx, fy, cx, cy` may stand in for `K`. The corpus writes one beside every rendered video (its
renderer's camera), `psag ingest` copies a user's; estimation reads the intrinsics from here only.
"""
from __future__ import annotations

import math
import pathlib
from dataclasses import dataclass

import numpy as np
import yaml

from psag.contracts import write_text
from psag.corpus.errors import CorpusError

CALIBRATION_FILE = "calibration.yaml"


@dataclass(frozen=True)
class Calibration:
    K: np.ndarray          # 3x3 px
    width: int
    height: int

    def check_size(self, width: int, height: int, where: str) -> None:
        """A clear error when the video's frames are not the size the intrinsics belong to."""
        if (width, height) != (self.width, self.height):
            raise CorpusError(f"{where}: the video is {width}x{height} px, its calibration is for "
                              f"{self.width}x{self.height} px (calibrate at the video's resolution)")


def _matrix(doc: dict, where: str) -> np.ndarray:
    if "K" in doc:
        try:
            K = np.asarray(doc["K"], float)
        except (TypeError, ValueError):
            K = np.zeros(0)
        if K.shape != (3, 3):
            raise CorpusError(f"{where}: 'K' must be a 3x3 matrix of numbers, got {doc['K']!r}")
    elif all(k in doc for k in ("fx", "fy", "cx", "cy")):
        try:
            fx, fy, cx, cy = (float(doc[k]) for k in ("fx", "fy", "cx", "cy"))
        except (TypeError, ValueError):
            raise CorpusError(f"{where}: fx, fy, cx, cy must be numbers") from None
        K = np.array([[fx, 0.0, cx], [0.0, fy, cy], [0.0, 0.0, 1.0]])
    else:
        raise CorpusError(f"{where}: no intrinsics (give 'K' as a 3x3 matrix, or fx, fy, cx, cy)")
    if not np.all(np.isfinite(K)) or K[0, 0] <= 0 or K[1, 1] <= 0 or not np.allclose(K[2], [0, 0, 1]):
        raise CorpusError(f"{where}: K must be finite with fx, fy > 0 and last row [0, 0, 1], got {K.tolist()}")
    return K


def read_calibration(path: str | pathlib.Path) -> Calibration:
    """The calibration file at `path`; any problem is a CorpusError naming the file."""
    path = pathlib.Path(path)
    if not path.is_file():
        raise CorpusError(f"{path}: no calibration file (the camera intrinsics, see psag/corpus/calibration.py)")
    try:
        doc = yaml.safe_load(path.read_text())
    except (OSError, UnicodeDecodeError, yaml.YAMLError) as exc:
        raise CorpusError(f"{path}: not a readable YAML file ({exc.__class__.__name__}: {exc})") from None
    if not isinstance(doc, dict):
        raise CorpusError(f"{path}: expected a mapping with width, height and K, got {type(doc).__name__}")
    K = _matrix(doc, str(path))
    size = []
    for key in ("width", "height"):
        v = doc.get(key)
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v) or v < 1 or v != int(v):
            raise CorpusError(f"{path}: '{key}' must be a positive whole number of pixels, got {v!r}")
        size.append(int(v))
    return Calibration(K, *size)


def write_calibration(path: str | pathlib.Path, K: np.ndarray, width: int, height: int) -> pathlib.Path:
    """calibration.yaml for intrinsics K of images width x height, written atomically."""
    path = pathlib.Path(path)
    doc = {"width": int(width), "height": int(height),
           "K": [[float(v) for v in row] for row in np.asarray(K, float).reshape(3, 3)]}
    write_text(path, yaml.safe_dump(doc, default_flow_style=None, sort_keys=False))
    return path
