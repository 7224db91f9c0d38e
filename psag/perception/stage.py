"""Stage `perceive` for one video: backend (depth + detections), DIS flow, tracking, point clouds.

run(cfg, video) is pure (arrays in, arrays out): estimation from the video's frames, calibration and
prompt. run_video reads the corpus folder, writes data/perceive/<video>/ (percept.zarr,
tracks.parquet, detections.parquet, metrics.json) and the report picture; the evaluation against the
ground truth is a separate step, run where the video has ground truth and reported as skipped where
not. STAGE: the items are the corpus's videos; reports/metrics/perceive.json holds, per backend, each
video's metrics and their means (the seconds of its run: reports/bench/timings/perceive.json).
"""
from __future__ import annotations

import dataclasses
import pathlib
from dataclasses import dataclass

import numpy as np

from psag import evaluation
from psag.contracts import atomic_zarr, write_frames, write_json
from psag.contracts.frames import intrinsics as intrinsics_attr
from psag.corpus.prompt import HAND
from psag.determinism import pin
from psag.perception.backends import Detection, VideoInput, check_output, make_backend
from psag.perception.config import PerceiveConfig
from psag.perception.contracts import DETECTIONS, TRACKS
from psag.perception.errors import PerceptionError
from psag.perception.flow import fb_consistent, video_flows
from psag.perception.geometry import backproject
from psag.perception.tracker import TrackResult, track
from psag.stage import Item, ItemResult, Stage, Workspace

SUMMARY_KEYS = ("depth_abs_rel", "depth_delta1", "temporal_consistency", "flow_epe_px", "mask_iou")


@dataclass
class Percept:
    video: VideoInput
    backend: str
    depth: np.ndarray            # (T, H, W) m
    detections: list[list[Detection]]
    flow_fwd: np.ndarray         # (T-1, H, W, 2)
    flow_bwd: np.ndarray
    flow_valid: np.ndarray       # (T-1, H, W) bool
    tracks: TrackResult
    weights_dir: str | None = None   # the models backend's weights (the depth stage fine-tunes them)


def run(cfg: PerceiveConfig, video: VideoInput, progress: bool = True) -> Percept:
    backend = make_backend(cfg)
    # only the oracle is handed the corpus folder (its ground truth); a perceiving backend sees the
    # frames, the intrinsics and the prompt's categories
    given = video if getattr(backend, "reads_ground_truth", False) else dataclasses.replace(video, source_dir=None)
    frames = check_output(video, backend.perceive(given, progress), backend.name)
    dets = [f.detections for f in frames]
    where = f"video {video.video_id!r} ({video.source_dir / 'video.mp4' if video.source_dir else 'frames'})"
    if not any(dets):
        raise PerceptionError(f"{where}: the prompt {list(video.labels)} finds nothing "
                              f"in any of {len(frames)} frames (backend {backend.name})")
    if HAND in video.labels and not any(d.label == HAND for ds in dets for d in ds):
        raise PerceptionError(f"{where}: no hand in any of its {len(frames)} frames (backend {backend.name}); "
                              "the PSAG is rooted at the hand that acts")
    fwd, bwd = video_flows(video.frames, cfg.flow.preset, progress, f"flow {video.video_id}")
    valid = np.stack([fb_consistent(f, b, cfg.flow.fb_threshold_px) for f, b in zip(fwd, bwd)]) \
        if len(fwd) else np.zeros((0, *video.shape), bool)
    tracks = track(dets, fwd, bwd, cfg.tracker, video.shape)
    if not tracks.labels:
        raise PerceptionError(f"video {video.video_id!r}: no detection of {list(video.labels)} lasted "
                              f"{cfg.tracker.min_length} frames; nothing to track")
    weights = cfg.models.weights_dir if backend.name == "models" else None
    return Percept(video, backend.name, np.stack([f.depth for f in frames]), dets, fwd, bwd, valid, tracks, weights)


def _box(mask: np.ndarray) -> list[int]:
    ys, xs = np.nonzero(mask)
    return [int(xs.min()), int(ys.min()), int(xs.max()) + 1, int(ys.max()) + 1] if len(xs) else [0, 0, 0, 0]


def write_percept(p: Percept, out_dir: pathlib.Path) -> dict[str, str]:
    out_dir.mkdir(parents=True, exist_ok=True)
    H, W = p.video.shape
    K = p.video.K
    intr = intrinsics_attr(K[0, 0], K[1, 1], K[0, 2], K[1, 2], W, H)
    attrs = {"video": p.video.video_id, "backend": p.backend, "prompt": list(p.video.labels), "fps": p.video.fps,
             "tracks": {str(k): v for k, v in p.tracks.labels.items()}, "intrinsics": intr,
             "camera_convention": "OpenCV (x right, y down, z forward)"}
    # the same keys for every backend; the depth stage fine-tunes the weights named here (models only)
    attrs["models_weights_dir"] = str(pathlib.Path(p.weights_dir).resolve()) if p.weights_dir is not None else None
    points = np.stack([backproject(d, K) for d in p.depth]).astype(np.float32)
    with atomic_zarr(out_dir / "percept.zarr", attrs) as g:
        write_frames(g, "rgb", np.stack(p.video.frames), ("frame", "y", "x", "c"), "1")
        write_frames(g, "depth_raw", p.depth.astype(np.float32), ("frame", "y", "x"), "m", intrinsics=intr)
        write_frames(g, "instance", p.tracks.instance, ("frame", "y", "x"), "1", intrinsics=intr)
        write_frames(g, "flow_fwd", p.flow_fwd, ("frame", "y", "x", "uv"), "px", pair="t -> t+1")
        write_frames(g, "flow_bwd", p.flow_bwd, ("frame", "y", "x", "uv"), "px", pair="t+1 -> t")
        write_frames(g, "flow_valid", p.flow_valid, ("frame", "y", "x"), "1")
        write_frames(g, "points", points, ("frame", "y", "x", "xyz"), "m", frame="camera", intrinsics=intr)
    rows = []
    for r in p.tracks.rows:
        m = p.tracks.instance[r["frame"]] == r["track"]
        rows.append(dict(frame=r["frame"], track=r["track"], label=r["label"], score=r["score"], source=r["source"],
                         area_px=int(m.sum()), box=_box(m),
                         depth_median_m=float(np.median(p.depth[r["frame"]][m])) if m.any() else None))
    TRACKS.write(rows, out_dir / "tracks.parquet")
    det_rows = [dict(frame=t, index=j, label=d.label, score=d.score, box=list(d.box), area_px=int(d.mask.sum()),
                     track=p.tracks.assignment[t][j]) for t, ds in enumerate(p.detections) for j, d in enumerate(ds)]
    DETECTIONS.write(det_rows, out_dir / "detections.parquet")
    return {"percept": str(out_dir / "percept.zarr"), "tracks": str(out_dir / "tracks.parquet"),
            "detections": str(out_dir / "detections.parquet")}


def run_video(cfg: PerceiveConfig, video_id: str, corpus_dir: pathlib.Path, out_dir: pathlib.Path,
              reports_dir: pathlib.Path | None = None, progress: bool = True) -> dict[str, str]:
    from psag.corpus.reader import CorpusVideo
    from psag.perception.evaluate import evaluate
    from psag.perception.figures import percept_figure
    from psag.perception.groundtruth import read_ground_truth
    from psag.perception.video import read_video

    pin(cfg.seed)
    video = read_video(corpus_dir / video_id, video_id, cfg.prompts.get(video_id))
    p = run(cfg, video, progress)
    paths = write_percept(p, pathlib.Path(out_dir))
    # evaluation: only here, after estimation, and only where the video has ground truth
    has_gt = CorpusVideo(corpus_dir / video_id).has_ground_truth
    gt = read_ground_truth(corpus_dir / video_id, video_id) if has_gt else None
    scores = {"backend": p.backend, "frames": len(video.frames), "evaluation": evaluation.status(has_gt)}
    scores.update(evaluate(p, gt) if gt is not None else {})   # no timings: the cached record has them
    write_json(pathlib.Path(out_dir) / "metrics.json", _finite(scores))
    paths["metrics"] = str(pathlib.Path(out_dir) / "metrics.json")
    if reports_dir is not None:
        paths["figure"] = str(percept_figure(p, gt, cfg.report_frames, reports_dir / f"{video_id}.png"))
    return paths


def _finite(obj):
    """NaN (no such pixels) as null: JSON has no NaN."""
    if isinstance(obj, dict):
        return {k: _finite(v) for k, v in obj.items()}
    if isinstance(obj, float) and not np.isfinite(obj):
        return None
    return obj


def items(cfg: PerceiveConfig, ws: Workspace) -> list[Item]:
    from psag.corpus.reader import corpus_videos
    from psag.perception.items import corpus_inputs, perceive_params
    # the learned backend's networks are an input (retrained models re-perceive every video)
    models = {"vision": ws.root / cfg.learned.models_dir} if cfg.backend == "learned" else {}
    return [Item(id=v, params=perceive_params(cfg, v), inputs={**corpus_inputs(ws.data("corpus"), v), **models},
                 out_dir=ws.data("perceive") / v, reports=ws.reports("perceive")) for v in corpus_videos(ws)]


def run_item(cfg: PerceiveConfig, item: Item, inputs, out_dir: pathlib.Path) -> ItemResult:
    return ItemResult(run_video(cfg, item.id, inputs["video"].parent.parent, out_dir, item.reports))


def summary(cfg: PerceiveConfig, ws: Workspace, results) -> dict:
    from psag.perception.items import summarize_by_backend
    return summarize_by_backend(ws, "perceive", results, SUMMARY_KEYS)


STAGE = Stage(name="perceive", config=PerceiveConfig, entry=__name__, items=items, run_item=run_item,
              summarize=summary)
