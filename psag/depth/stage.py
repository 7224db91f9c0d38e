"""Stage `depth` for one video: read percept.zarr, optimize consistent depth and camera poses,
write data/depth/<video>/depth.zarr and metrics.json (and the report picture), atomically.

depth.zarr (one chunk per frame): depth (frame, y, x) float32 m with intrinsics;
world_from_camera (frame, row, col) float32, estimated from the video (world = camera 0's frame);
points (frame, y, x, xyz) float32 m, the semantic point cloud in that world (labels: percept
`instance`); dynamic (frame, y, x) bool, the pixels of tracks found moving (kept out of the losses).
Evaluation against the corpus ground truth runs after the estimate, where the video has ground truth
(reported as skipped where not). STAGE: the items are the corpus's videos; reports/metrics/depth.json
holds, per perception backend, each video's before/after metrics and their means (the seconds of its
run: reports/bench/timings/depth.json).
"""
from __future__ import annotations

import pathlib

import numpy as np

from psag.contracts import atomic_zarr, write_frames, write_json
from psag import evaluation
from psag.depth.config import DepthConfig
from psag.determinism import pin
from psag.depth.optimize import consistent_depth
from psag.corpus.reader import CorpusVideo
from psag.perception.errors import PerceptionError
from psag.perception.geometry import backproject
from psag.perception.reader import PerceptStore
from psag.stage import Item, ItemResult, Stage, Workspace

SUMMARY_KEYS = tuple(f"{w}.{k}" for w in ("before", "after")
                     for k in ("abs_rel", "delta1", "abs_rel_scale_aligned", "temporal_consistency")) + \
    ("improvement.abs_rel", "improvement.temporal_consistency", "poses.translation_m", "poses.rotation_deg")


def _dynamic_masks(instance: np.ndarray, moving: list[list[int]]) -> np.ndarray:
    T = instance.shape[0]
    dyn = np.zeros(instance.shape, bool)
    for t in range(T):
        ids = set(moving[t - 1] if t > 0 and t - 1 < len(moving) else []) | set(moving[t] if t < len(moving) else [])
        if ids:
            dyn[t] = np.isin(instance[t], sorted(ids))
    return dyn


def run_video(cfg: DepthConfig, video_id: str, percept_dir: pathlib.Path, corpus_dir: pathlib.Path | None,
              out_dir: pathlib.Path, reports_dir: pathlib.Path | None = None, progress: bool = True) -> dict[str, str]:
    pin(cfg.seed)   # one thread: reproducible sums (and 2 shared cores: more threads only contend)
    out_dir = pathlib.Path(out_dir)
    p = PerceptStore(pathlib.Path(percept_dir) / video_id, video_id).read()
    if p["depth_raw"].shape[0] < 2:
        raise PerceptionError(f"video {video_id!r}: {p['depth_raw'].shape[0]} frames; consistent depth needs 2")
    network = p["attrs"].get("models_weights_dir") if p["attrs"].get("backend") == "models" else None
    res = consistent_depth(p["depth_raw"], p["K"], p["rgb"], p["flow_fwd"], p["flow_bwd"], p["instance"],
                           p["labels"], cfg, progress, f"consistent depth {video_id}", network=network)
    intr = p["attrs"]["intrinsics"]
    W = res.world_from_camera
    points = np.stack([backproject(d, p["K"]) @ W[t][:3, :3].T + W[t][:3, 3] for t, d in enumerate(res.depth)])
    attrs = {"video": video_id, "backend": p["attrs"].get("backend"),
             "world": "camera 0 at the start of the video (estimated poses)",
             "tracks": p["attrs"]["tracks"], "intrinsics": intr, "log_scale": res.log_scale.tolist(),
             "shift_m": res.shift_m.tolist(), "losses": res.losses, "moving_tracks": res.moving,
             "camera_convention": "OpenCV (x right, y down, z forward)",
             "method": "fine-tuned depth network" if network else "per-video depth correction"}
    with atomic_zarr(out_dir / "depth.zarr", attrs) as g:
        write_frames(g, "depth", res.depth, ("frame", "y", "x"), "m", intrinsics=intr)
        write_frames(g, "world_from_camera", W.astype(np.float32), ("frame", "row", "col"), "m")
        write_frames(g, "points", points.astype(np.float32), ("frame", "y", "x", "xyz"), "m", frame="world")
        write_frames(g, "dynamic", _dynamic_masks(p["instance"], res.moving), ("frame", "y", "x"), "1")
    paths = {"depth": str(out_dir / "depth.zarr")}
    gt = None
    if corpus_dir is not None and CorpusVideo(pathlib.Path(corpus_dir) / video_id).has_ground_truth:
        from psag.perception.groundtruth import read_ground_truth
        gt = read_ground_truth(pathlib.Path(corpus_dir) / video_id, video_id)
        if gt.depth.shape != p["depth_raw"].shape:
            raise PerceptionError(f"video {video_id!r}: the percept has frames {p['depth_raw'].shape}, the corpus "
                                  f"{gt.depth.shape}: the corpus changed since perceive ran (run perceive again)")
    scores = {"backend": p["attrs"].get("backend"), "evaluation": evaluation.status(gt is not None)}
    if gt is not None:
        from psag.depth.evaluate import evaluate
        scores.update(evaluate(p["depth_raw"], res.depth, W, gt))
    scores.update(pairs=res.pairs, correspondences=res.correspondences, losses=res.losses)
    write_json(out_dir / "metrics.json", _finite(scores))
    paths["metrics"] = str(out_dir / "metrics.json")
    if reports_dir is not None:
        from psag.depth.figures import depth_figure
        paths["figure"] = str(depth_figure(video_id, p["rgb"], p["depth_raw"], res.depth,
                                           gt.depth if gt is not None else None, cfg.report_frames,
                                           pathlib.Path(reports_dir) / f"{video_id}.png"))
    return paths


def _finite(obj):
    if isinstance(obj, dict):
        return {k: _finite(v) for k, v in obj.items()}
    if isinstance(obj, list):
        return [_finite(v) for v in obj]
    if isinstance(obj, float) and not np.isfinite(obj):
        return None
    return obj


def items(cfg: DepthConfig, ws: Workspace) -> list[Item]:
    from psag.config import to_plain
    from psag.corpus.reader import corpus_videos
    from psag.perception.items import corpus_inputs

    def inputs(v):
        scoring = {k: p for k, p in corpus_inputs(ws.data("corpus"), v).items() if k in ("gt", "nodes")}
        return {"percept": ws.data("perceive") / v / "percept.zarr", **scoring}
    return [Item(id=v, params=to_plain(cfg), inputs=inputs(v), out_dir=ws.data("depth") / v,
                 reports=ws.reports("depth")) for v in corpus_videos(ws)]


def run_item(cfg: DepthConfig, item: Item, inputs, out_dir: pathlib.Path) -> ItemResult:
    percept_dir = inputs["percept"].parent.parent
    corpus_dir = inputs["gt"].parent.parent if "gt" in inputs else None
    return ItemResult(run_video(cfg, item.id, percept_dir, corpus_dir, out_dir, item.reports))


def summary(cfg: DepthConfig, ws: Workspace, results) -> dict:
    from psag.perception.items import summarize_by_backend
    return summarize_by_backend(ws, "depth", results, SUMMARY_KEYS)


STAGE = Stage(name="depth", config=DepthConfig, entry=__name__, items=items, run_item=run_item, summarize=summary)
