"""`oracle` backend: the corpus ground truth through the error model (psag.perception.error_model).

An upper bound, not perception from the video: object count, identity and category come from the
ground truth, and the depth stage's correction has the form of the error model. Detections are made
per frame from the ground-truth instance masks of objects whose category is named in the prompt;
their order is shuffled and they carry no identity, as a detector's would. A video without ground
truth (a user's) is refused.
"""
from __future__ import annotations

import zlib

import numpy as np
from tqdm import tqdm

from psag.perception.backends.base import Detection, FramePercept, VideoInput
from psag.perception.error_model import corrupt_depth, jitter_mask, spurious_masks
from psag.perception.errors import PerceptionError
from psag.perception.groundtruth import read_ground_truth


class OracleBackend:
    name = "oracle"
    reads_ground_truth = True     # the perceive stage hands it the corpus folder (no other backend gets it)

    def __init__(self, cfg):
        self.cfg = cfg.oracle

    def perceive(self, video: VideoInput, progress: bool = True) -> list[FramePercept]:
        from psag.corpus.reader import GT_STORE, CorpusVideo
        if video.source_dir is None or not CorpusVideo(video.source_dir).has_ground_truth:
            where = video.source_dir / GT_STORE if video.source_dir is not None else "its corpus folder"
            raise PerceptionError(f"video {video.video_id!r}: the oracle backend passes ground truth through an error "
                                  f"model, and there is none ({where} missing); a video without ground truth needs "
                                  "a backend that perceives (perceive.backend: learned or models)")
        gt = read_ground_truth(video.source_dir, video.video_id)
        if gt.frames != len(video.frames) or gt.depth.shape[1:] != video.shape:
            raise PerceptionError(f"video {video.video_id!r}: ground truth has {gt.frames} frames of "
                                  f"{gt.depth.shape[1:]}, the video {len(video.frames)} of {video.shape}")
        wanted = {k: c for k, c in gt.category.items() if c in video.labels}
        present = {int(k) for k in np.unique(gt.instance)}
        if not (set(wanted) & present):
            raise PerceptionError(f"video {video.video_id!r}: the prompt {list(video.labels)} finds nothing "
                                  f"(objects seen: {sorted({gt.category[k] for k in present if k in gt.category})})")
        seed = self.cfg.seed * 1_000_003 + zlib.crc32(video.video_id.encode())
        rng = np.random.default_rng(seed)
        depth = corrupt_depth(gt.depth, self.cfg.depth_error, rng)
        err = self.cfg.detection_error
        out = []
        for t in tqdm(range(gt.frames), desc=f"oracle perception {video.video_id}", disable=not progress, leave=False):
            dets = []
            for k, label in wanted.items():
                mask = gt.instance[t] == k
                if mask.sum() < err.min_area_px or rng.random() < err.miss_rate:
                    continue
                m = jitter_mask(mask, err.boundary_jitter_px, rng)
                if m.sum() >= err.min_area_px:
                    score = float(np.clip(rng.normal(err.score_mean, 0.08), 0.05, 1.0))
                    dets.append(Detection(label, score, m))
            for m in spurious_masks(video.shape, err, rng):
                dets.append(Detection(str(rng.choice(video.labels)), float(rng.uniform(0.1, 0.5)), m))
            order = rng.permutation(len(dets))
            out.append(FramePercept(depth[t], [dets[i] for i in order]))
        return out
