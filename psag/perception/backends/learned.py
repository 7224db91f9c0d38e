"""`learned` backend: the networks the `vision` stage trained here (psag.vision), from the video alone.

It sees the decoded frames, the calibration's K and the prompt's words, nothing else (no ground
truth, no corpus folder): the depth U-Net gives metric depth per frame (its scale from K's focal
length), the segmentation U-Net class probabilities over the closed vocabulary and instance-centre
offsets, grouped into one detection per instance of every category the prompt names. A prompt word
selects the category of that name (singular or plural, spaces for underscores, or a listed
synonym); words naming no category are not detected, and a prompt naming none is an error.
"""
from __future__ import annotations

import functools
import pathlib
from dataclasses import dataclass

from tqdm import tqdm

from psag.perception.backends.base import Detection, FramePercept, VideoInput
from psag.perception.errors import PerceptionError

SYNONYMS = {"water": "liquid", "juice": "liquid", "milk": "liquid", "cutting_board": "board",
            "chopping_board": "board", "pizza_cutter": "slicer", "pizza_slicer": "slicer", "glass": "cup",
            "bowl": "cup", "pin": "rolling_pin", "vegetable": "cucumber", "stone": "pit", "seed": "pit"}


@dataclass(frozen=True)
class LearnedConfig:
    models_dir: str = "data/vision/default"   # the vision stage's output folder (vision.dir of the profile)
    batch: int = 8                             # frames per forward pass


def category_of(word: str, vocabulary) -> str | None:
    """The vocabulary category a prompt word names, or None."""
    w = word.strip().lower().replace("-", "_").replace(" ", "_")
    for cand in (w, w[:-1] if w.endswith("s") else w, w[:-2] if w.endswith("es") else w):
        if cand in vocabulary:
            return cand
        if cand in SYNONYMS:
            return SYNONYMS[cand]
    return None


def prompt_categories(labels, vocabulary) -> dict[str, str]:
    """prompt label -> category, for the labels that name one."""
    return {lab: c for lab in labels if (c := category_of(lab, vocabulary)) is not None}


@functools.lru_cache(maxsize=2)
def _models(models_dir: str):
    from psag.vision.infer import load
    try:
        return load(models_dir)
    except (FileNotFoundError, ValueError) as exc:
        raise PerceptionError(f"perceive.learned.models_dir: {exc}") from None


class LearnedBackend:
    name = "learned"

    def __init__(self, cfg):
        self.cfg = getattr(cfg, "learned", None) or LearnedConfig()
        if not pathlib.Path(self.cfg.models_dir).is_dir():
            raise PerceptionError(f"perceive.learned.models_dir: no trained vision models at "
                                  f"{pathlib.Path(self.cfg.models_dir).resolve()}; run `psag run vision`")

    def perceive(self, video: VideoInput, progress: bool = True) -> list[FramePercept]:
        from psag.vision.infer import instances, predict
        from psag.vision.nets import CATEGORIES

        m = _models(str(self.cfg.models_dir))
        wanted = prompt_categories(video.labels, CATEGORIES[1:])
        if not wanted:
            raise PerceptionError(f"video {video.video_id!r}: the prompt {list(video.labels)} names no category the "
                                  f"learned backend knows ({', '.join(CATEGORIES[1:])})")
        label_of = {CATEGORIES.index(c): lab for lab, c in reversed(list(wanted.items()))}
        H, W = video.shape
        scale = W / m.width
        out = []
        bar = tqdm(total=len(video.frames), desc=f"learned perception {video.video_id}", disable=not progress, leave=False)
        for i in range(0, len(video.frames), self.cfg.batch):
            for p in predict(m, list(video.frames[i:i + self.cfg.batch]), video.K):
                dets = [Detection(label_of[c], score, mask) for c, score, mask in instances(p, sorted(label_of), m.group, scale)]
                out.append(FramePercept(p.depth.clip(min=1e-3), dets))
                bar.update(1)
        bar.close()
        return out
