"""`models` backend: ZoeDepth (metric depth), Grounding DINO (prompted boxes) and SAM (masks from
the boxes) through transformers, loaded from a local weights folder and never downloaded.

<weights_dir>/zoedepth, <weights_dir>/grounding_dino and <weights_dir>/sam each hold what
`save_pretrained` writes for the model and its processor (e.g. Intel/zoedepth-nyu-kitti,
IDEA-Research/grounding-dino-tiny, facebook/sam-vit-base fetched elsewhere and copied here).
"""
from __future__ import annotations

import functools
import math
import pathlib

import numpy as np
from tqdm import tqdm

from psag.perception.backends.base import Detection, FramePercept, VideoInput
from psag.perception.errors import PerceptionError

PARTS = ("zoedepth", "grounding_dino", "sam")


def weights_dirs(weights_dir: str | pathlib.Path) -> dict[str, pathlib.Path]:
    """The three model folders, or a PerceptionError naming the first one that is missing."""
    root = pathlib.Path(weights_dir)
    out = {}
    for part in PARTS:
        d = root / part
        if not (d / "config.json").is_file():
            raise PerceptionError(f"perceive.models.weights_dir: no {part} weights at {d.resolve()} "
                                  f"(expected a save_pretrained folder with config.json; nothing is downloaded)")
        out[part] = d
    return out


@functools.lru_cache(maxsize=2)
def _load(weights_dir: str, device: str):
    import torch
    from transformers import (AutoImageProcessor, GroundingDinoForObjectDetection, GroundingDinoProcessor,
                              SamModel, SamProcessor, ZoeDepthForDepthEstimation)

    d = weights_dirs(weights_dir)
    torch.set_num_threads(1)
    kw = {"local_files_only": True}
    return {
        "zoe": ZoeDepthForDepthEstimation.from_pretrained(d["zoedepth"], **kw).to(device).eval(),
        "zoe_proc": AutoImageProcessor.from_pretrained(d["zoedepth"], **kw),
        "dino": GroundingDinoForObjectDetection.from_pretrained(d["grounding_dino"], **kw).to(device).eval(),
        "dino_proc": GroundingDinoProcessor.from_pretrained(d["grounding_dino"], **kw),
        "sam": SamModel.from_pretrained(d["sam"], **kw).to(device).eval(),
        "sam_proc": SamProcessor.from_pretrained(d["sam"], **kw),
    }


def zoe_postprocess(pred, source_hw: tuple[int, int], padded: bool):
    """Depth (H, W) from ZoeDepth's output: undo the reflection padding of its processor, then resize."""
    import torch.nn.functional as F

    H, W = source_hw
    if padded:   # ZoeDepth pads int(sqrt(side / 2) * 3) px on each side before resizing
        ph, pw = int(math.sqrt(H / 2) * 3), int(math.sqrt(W / 2) * 3)
        up = F.interpolate(pred[None, None], size=(H + 2 * ph, W + 2 * pw), mode="bilinear", align_corners=False)[0, 0]
        return up[ph:ph + H, pw:pw + W]
    return F.interpolate(pred[None, None], size=(H, W), mode="bilinear", align_corners=False)[0, 0]


def match_label(phrase: str, labels) -> str | None:
    """The prompt label a detected phrase names (exact, else the longest label inside the phrase)."""
    phrase = phrase.strip().lower()
    if phrase in labels:
        return phrase
    inside = [lab for lab in labels if lab in phrase]
    return max(inside, key=len) if inside else None


class ModelsBackend:
    name = "models"

    def __init__(self, cfg):
        self.cfg = cfg.models
        weights_dirs(self.cfg.weights_dir)          # fail early, naming the missing folder

    def perceive(self, video: VideoInput, progress: bool = True) -> list[FramePercept]:
        import torch

        m = _load(str(self.cfg.weights_dir), self.cfg.device)
        prompt = " . ".join(video.labels) + " ."
        padded = bool(getattr(m["zoe_proc"], "do_pad", False))
        out = []
        for frame in tqdm(video.frames, desc=f"models perception {video.video_id}", disable=not progress, leave=False):
            H, W = frame.shape[:2]
            with torch.no_grad():
                z = m["zoe_proc"](images=[frame], return_tensors="pt").to(self.cfg.device)
                depth = zoe_postprocess(m["zoe"](**z).predicted_depth[0], (H, W), padded)
                g = m["dino_proc"](images=[frame], text=[prompt], return_tensors="pt").to(self.cfg.device)
                res = m["dino_proc"].post_process_grounded_object_detection(
                    m["dino"](**g), g["input_ids"], threshold=self.cfg.box_threshold,
                    text_threshold=self.cfg.text_threshold, target_sizes=[(H, W)])[0]
            phrases = res.get("text_labels", res.get("labels"))
            keep = []
            for box, score, phrase in zip(res["boxes"].tolist(), res["scores"].tolist(), phrases):
                label = match_label(str(phrase), video.labels)
                x0, y0, x1, y1 = (float(np.clip(v, 0, s - 1)) for v, s in zip(box, (W, H, W, H)))
                if label is not None and x1 > x0 and y1 > y0:
                    keep.append((score, label, [x0, y0, x1, y1]))
            keep = sorted(keep, key=lambda k: -k[0])[: self.cfg.max_detections]
            dets = []
            if keep:
                with torch.no_grad():
                    s = m["sam_proc"](images=[frame], input_boxes=[[k[2] for k in keep]], return_tensors="pt").to(self.cfg.device)
                    pred = m["sam"](**s, multimask_output=False)
                masks = m["sam_proc"].image_processor.post_process_masks(
                    pred.pred_masks.cpu(), s["original_sizes"].cpu(), s["reshaped_input_sizes"].cpu())[0][:, 0]
                for (score, label, _), mask in zip(keep, masks.numpy().astype(bool)):
                    if mask.any():
                        dets.append(Detection(label, float(score), mask))
            d = depth.cpu().numpy().astype(np.float32)
            out.append(FramePercept(np.maximum(d, 1e-3), dets))
        return out
