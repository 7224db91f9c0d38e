"""Evaluation of the `learned` perceive backend on corpus videos against their ground truth.

    PYTHONPATH=$PWD .venv/bin/python scripts/measure_learned.py CORPUS_DIR MODELS_DIR OUT.json [VIDEO ...]
    PYTHONPATH=$PWD .venv/bin/python scripts/measure_learned.py --raw STRIDE CORPUS_DIR MODELS_DIR OUT.json

--raw scores the backend's own output (no flow, no tracker) on every STRIDE-th frame: depth AbsRel and
the per-frame detections matched to the visible ground-truth objects (a quick look on a slow machine).

For every video (default: all in CORPUS_DIR) and two prompts, the corpus's full prompt (meta.json:
every label, hidden pit and distractors included, as the oracle's figures were measured) and the
one a person would type (the task's objects and the table, psag.corpus.scene's rule), it runs the
perceive stage's estimation (backend, DIS flow, tracker) and scores it with the stage's evaluation:
depth AbsRel of the raw network output, mask IoU of tracks matched to ground-truth objects, objects
missed (matched IoU < 0.5) and spurious tracks, and the same for the per-frame detections.
Evaluation code: it reads ground truth after estimation is done.
"""
from __future__ import annotations

import json
import pathlib
import sys
import time
import types

import numpy as np
from scipy.optimize import linear_sum_assignment

from psag.config import load_config
from psag.corpus.scene import load_spec
from psag.perception import metrics
from psag.perception.backends.learned import LearnedConfig
from psag.perception.config import PerceiveConfig
from psag.perception.errors import PerceptionError
from psag.perception.evaluate import evaluate
from psag.perception.groundtruth import read_ground_truth
from psag.perception.stage import run
from psag.perception.video import read_video

MATCH = 0.5


def user_prompt(spec) -> str:
    """The task's objects (roles hand, tool, object, receptacle) and the table: no pit, no distractor."""
    labels = []
    for o in spec.objects:
        lab = o.label or o.kind
        if (o.role != "other" or lab == "table") and lab not in labels:
            labels.append(lab)
    return ". ".join(labels) + "."


def frame_scores(p, gt) -> dict:
    """Per-frame detections against the visible ground-truth objects of the prompt's categories."""
    labels = set(p.video.labels)
    ious, missed, spurious, n = [], 0, 0, 0
    for t, dets in enumerate(p.detections):
        ids = [k for k, c in gt.category.items() if c in labels and (gt.instance[t] == k).sum() >= 20]
        g = [gt.instance[t] == k for k in ids]
        iou = np.zeros((len(g), len(dets)))
        for i, gm in enumerate(g):
            for j, d in enumerate(dets):
                iou[i, j] = np.logical_and(gm, d.mask).sum() / max(1, np.logical_or(gm, d.mask).sum())
        best = np.zeros(len(g))
        if iou.size:
            r, c = linear_sum_assignment(-iou)
            best[r] = iou[r, c]
        ious += best.tolist()
        missed += int((best < MATCH).sum())
        spurious += len(dets) - int((best >= MATCH).sum())
        n += len(g)
    return {"frame_mask_iou": float(np.mean(ious)) if ious else None, "frame_objects": n,
            "frame_missed": missed, "frame_spurious": spurious}


def main(corpus: pathlib.Path, models: pathlib.Path, out: pathlib.Path, videos: list[str]) -> None:
    base = load_config("perceive", PerceiveConfig, "params.yaml", profile="default")
    cfg = types.SimpleNamespace(**{f: getattr(base, f) for f in base.__dataclass_fields__})
    cfg.backend, cfg.learned = "learned", LearnedConfig(models_dir=str(models))
    videos = videos or sorted(p.name for p in corpus.iterdir() if (p / "video.mp4").is_file())
    result = {}
    for name in ("full", "user"):          # the oracle's prompt first: its figures compare
        for v in videos:
            meta = json.loads((corpus / v / "meta.json").read_text())
            prompt = meta["prompt"] if name == "full" else user_prompt(load_spec(meta["scene"]))
            t0 = time.perf_counter()
            video = read_video(corpus / v, v, prompt)
            video = type(video)(video.video_id, video.frames, video.K, video.labels, video.fps, None)  # no corpus folder
            try:
                p = run(cfg, video, progress=False)
            except PerceptionError as exc:          # reported, and the other videos are still done
                result.setdefault(v, {})[name] = {"error": str(exc), "prompt": prompt}
                print(v, name, "error:", exc, flush=True)
                continue
            secs = time.perf_counter() - t0
            gt = read_ground_truth(corpus / v, v)            # evaluation only, after estimation
            s = evaluate(p, gt)
            objs = [k for k, c in gt.category.items() if c in set(video.labels) and (gt.instance == k).any()]
            m = metrics.match_instances(p.tracks.instance, gt.instance, objs)
            good = {tr for tr, iou in m.values() if tr is not None and iou >= MATCH}
            s.update(frame_scores(p, gt), prompt=prompt, objects_missed=sum(iou < MATCH for _, iou in m.values()),
                     spurious_tracks=len(set(p.tracks.labels) - good), seconds=round(secs, 1))
            result.setdefault(v, {})[name] = s
            print(v, name, {k: s[k] for k in ("depth_abs_rel", "mask_iou", "objects", "tracks", "objects_missed",
                                               "spurious_tracks", "frame_mask_iou")}, flush=True)
            out.parent.mkdir(parents=True, exist_ok=True)
            out.write_text(json.dumps(result, indent=2, sort_keys=True, default=float))
    mean = {}
    for name in ("full", "user"):
        if any(name not in result[v] for v in result):
            continue
        ok = [v for v in result if "error" not in result[v][name]]
        for k in ("depth_abs_rel", "depth_delta1", "temporal_consistency", "mask_iou", "frame_mask_iou"):
            vals = [result[v][name][k] for v in ok if result[v][name].get(k) is not None]
            mean.setdefault(name, {})[k] = float(np.mean(vals)) if vals else None
        for k in ("objects", "objects_missed", "spurious_tracks", "tracks"):
            mean[name][k] = int(sum(result[v][name][k] for v in ok))
        mean[name]["failed_videos"] = sorted(set(result) - set(ok))
    result["mean"] = mean
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(result, indent=2, sort_keys=True, default=float))
    print(json.dumps(mean, indent=2))


def raw(stride: int, corpus: pathlib.Path, models: pathlib.Path, out: pathlib.Path) -> None:
    from psag.perception.backends.learned import LearnedBackend
    backend = LearnedBackend(types.SimpleNamespace(learned=LearnedConfig(models_dir=str(models))))
    result = {}
    for v in sorted(p.name for p in corpus.iterdir() if (p / "video.mp4").is_file()):
        meta = json.loads((corpus / v / "meta.json").read_text())
        for name, prompt in (("full", meta["prompt"]), ("user", user_prompt(load_spec(meta["scene"])))):
            video = read_video(corpus / v, v, prompt)
            idx = list(range(0, len(video.frames), stride))
            video = type(video)(v, tuple(video.frames[i] for i in idx), video.K, video.labels, video.fps, None)
            frames = backend.perceive(video, progress=False)
            gt = read_ground_truth(corpus / v, v)                  # evaluation only, after estimation
            depth = np.stack([f.depth for f in frames])
            p = types.SimpleNamespace(video=video, detections=[f.detections for f in frames])
            g = types.SimpleNamespace(category=gt.category, instance=gt.instance[idx])
            s = {"frames": idx, "prompt": prompt, "depth_abs_rel": metrics.abs_rel(depth, gt.depth[idx]),
                 "depth_delta1": metrics.delta1(depth, gt.depth[idx]), **frame_scores(p, g)}
            per = {}
            for t, dets in enumerate(p.detections):                # IoU per object (best detection of any label)
                for k, c in gt.category.items():
                    gm = g.instance[t] == k
                    if c in set(video.labels) and gm.sum() >= 20:
                        best = max((np.logical_and(gm, d.mask).sum() / np.logical_or(gm, d.mask).sum() for d in dets), default=0.0)
                        per.setdefault(gt.names[k], []).append(float(best))
            s["frame_iou_per_object"] = {k: round(float(np.mean(x)), 4) for k, x in sorted(per.items())}
            result.setdefault(v, {})[name] = s
            print(v, name, {k: s[k] for k in ("depth_abs_rel", "frame_mask_iou", "frame_objects", "frame_missed",
                                               "frame_spurious")}, flush=True)
            out.parent.mkdir(parents=True, exist_ok=True)
            out.write_text(json.dumps(result, indent=2, sort_keys=True, default=float))
    result["mean"] = {name: {k: float(np.mean([result[v][name][k] for v in result if v != "mean" and result[v][name][k] is not None]))
                             for k in ("depth_abs_rel", "depth_delta1", "frame_mask_iou")} for name in ("full", "user")}
    for name in ("full", "user"):
        for k in ("frame_objects", "frame_missed", "frame_spurious"):
            result["mean"][name][k] = int(sum(result[v][name][k] for v in result if v != "mean"))
    out.write_text(json.dumps(result, indent=2, sort_keys=True, default=float))
    print(json.dumps(result["mean"], indent=2))


if __name__ == "__main__":
    if sys.argv[1] == "--raw":
        raw(int(sys.argv[2]), pathlib.Path(sys.argv[3]), pathlib.Path(sys.argv[4]), pathlib.Path(sys.argv[5]))
        sys.exit(0)
    main(pathlib.Path(sys.argv[1]), pathlib.Path(sys.argv[2]), pathlib.Path(sys.argv[3]), sys.argv[4:])
