"""Stage `corpus`: render every demonstration video of the corpus with its ground truth, and import
the users' videos (videos/<id>/, filed by `psag ingest`: psag.corpus.user) without any.

Items are the videos of corpus.videos and the users' videos; a rendered one writes data/corpus/<video>/
(video.mp4, calibration.yaml, prompt.txt, gt.zarr, tables, meta.json, contact_sheet.png) and
reports/corpus/<video>.png, a user's its video.mp4, calibration.yaml, prompt.txt and meta.json. Once every video ran, the
summary (reports/metrics/corpus.json) and the manifest (data/corpus/manifest.parquet) cover the
videos that were done. An item's key holds its spec file's content (an input), so editing one
scene re-renders that video alone.
"""
from __future__ import annotations

import json
import os
import pathlib

import pyarrow as pa

from psag.config import to_plain
from psag.contracts import TableContract
from psag.corpus.config import CorpusConfig
from psag.corpus.contact_sheet import contact_sheet, write_png
from psag.corpus.errors import CorpusError
from psag.corpus.scene import load_spec, spec_path
from psag.stage import Item, ItemResult, Stage, Workspace

MANIFEST = TableContract(
    name="corpus_manifest", version=3,   # v3: paths relative to the manifest's folder
    fields=tuple(pa.field(n, t, nullable=nl) for n, t, nl in (
        ("video", pa.string(), False), ("task", pa.string(), True), ("scene", pa.string(), True),
        ("frames", pa.int32(), False), ("fps", pa.float64(), False), ("width", pa.int32(), False),
        ("height", pa.int32(), False), ("success", pa.bool_(), True), ("dir", pa.string(), False),
        ("video_path", pa.string(), False), ("gt_path", pa.string(), True), ("meta_path", pa.string(), False))),
)   # task, scene and gt_path are null for a user's video


def list_videos(cfg: CorpusConfig) -> list[str]:
    return sorted(cfg.videos)


def _video(cfg: CorpusConfig, video_id: str):
    if video_id not in cfg.videos:
        raise CorpusError(f"video {video_id!r}: not in corpus.videos (have {sorted(cfg.videos)})")
    return cfg.videos[video_id]


def video_params(cfg: CorpusConfig, video_id: str) -> dict:
    """What this video depends on (written into meta.json): its entry, the shared render/sim/gt
    settings, its spec's hash."""
    spec = load_spec(_video(cfg, video_id).scene, video_id)
    return {**video_params_plain(cfg, video_id), "scene_digest": spec.digest}


def video_inputs(cfg: CorpusConfig, video_id: str) -> list[str]:
    """Files a video reads besides the code: its scene spec."""
    return [str(spec_path(_video(cfg, video_id).scene))]


def run_video(cfg: CorpusConfig, video_id: str, out_dir: pathlib.Path, progress: bool = True,
              reports_dir: pathlib.Path | None = None) -> dict[str, str]:
    """Simulate, render and write one demonstration with its ground truth; returns artifact paths."""
    from psag.corpus import io
    from psag.corpus.demo import simulate_and_render
    from psag.corpus.world import build_world

    out_dir = pathlib.Path(out_dir)
    v = _video(cfg, video_id)
    spec = load_spec(v.scene, video_id)
    world = build_world(spec, cfg, v.seed, video_id)
    rec = simulate_and_render(world, cfg, v.seconds, v.seed, video_id, progress)
    out_dir.mkdir(parents=True, exist_ok=True)
    paths = {"gt": str(out_dir / "gt.zarr")}
    io.write_gt(out_dir / "gt.zarr", rec, cfg.render.fps)
    paths.update(io.write_tables(out_dir, rec))
    io.write_video(out_dir / "video.mp4", rec.rgb, cfg.render.fps)
    paths["video"] = str(out_dir / "video.mp4")
    paths.update(io.write_user_inputs(out_dir, rec))
    sheet = contact_sheet(rec.rgb, rec.instance, rec.depth, rec.labels, cfg.render.contact_sheet_frames,
                          f"{video_id} ({spec.task})")
    write_png(out_dir / "contact_sheet.png", sheet)
    paths["contact_sheet"] = str(out_dir / "contact_sheet.png")
    if reports_dir is not None:
        write_png(pathlib.Path(reports_dir) / f"{video_id}.png", sheet)
        paths["report_sheet"] = str(pathlib.Path(reports_dir) / f"{video_id}.png")
    # no timings in meta.json: the cached record keeps the seconds, so a re-render is byte-identical
    io.write_meta(out_dir / "meta.json", rec, video_id, video_params(cfg, video_id))
    paths["meta"] = str(out_dir / "meta.json")
    return paths


def summarize(cfg: CorpusConfig, results: dict[str, dict]) -> dict:
    """Per video: the task's success check, from each meta.json (the corpus flow adds the seconds)."""
    out = {}
    for video, paths in sorted(results.items()):
        meta = json.loads(pathlib.Path(paths["meta"]).read_text())
        if meta.get("source") == "user":
            out[video] = {"source": "user", "ground_truth": False, "frames": meta["frames"]}
            continue
        s = meta["success"]
        out[video] = {"task": meta["task"], "success": bool(s.get("success")),
                      **{k: v for k, v in s.items() if isinstance(v, (int, float)) and not isinstance(v, bool)},
                      "frames": meta["frames"],
                      "particles": meta["particles"]}
    out["all_succeeded"] = all(v["success"] for v in out.values() if isinstance(v, dict) and "success" in v)
    return out


def write_manifest(results: dict[str, dict], path) -> None:
    """One row per video; its paths relative to the manifest's folder, so a clone elsewhere writes the same
    bytes (absolute paths made data/corpus's hash differ between checkouts)."""
    path = pathlib.Path(path)
    here = path.parent.resolve()

    def rel(p) -> str | None:
        return None if p is None else os.path.relpath(pathlib.Path(p).resolve(), here)

    rows = []
    for video, paths in sorted(results.items()):
        meta = json.loads(pathlib.Path(paths["meta"]).read_text())
        rows.append(dict(video=video, task=meta.get("task"), scene=meta.get("scene"), frames=meta["frames"],
                         fps=meta["fps"], width=meta["width"], height=meta["height"],
                         success=meta.get("success", {}).get("success"), dir=rel(pathlib.Path(paths["meta"]).parent),
                         video_path=rel(paths["video"]), gt_path=rel(paths.get("gt")), meta_path=rel(paths["meta"])))
    MANIFEST.write(rows, path)


def items(cfg: CorpusConfig, ws: Workspace) -> list[Item]:
    """Rendered videos (key: the video's entry and the shared settings, and its spec file's content, an
    input) and the users' videos (key: their three files)."""
    from psag.corpus.calibration import CALIBRATION_FILE
    from psag.corpus.prompt import PROMPT_FILE
    from psag.corpus.reader import USER_VIDEOS, VIDEO_FILE, corpus_videos

    out = []
    for v in corpus_videos(ws):
        if v in cfg.videos:
            out.append(Item(id=v, params=video_params_plain(cfg, v), inputs={"scene": spec_path(cfg.videos[v].scene)},
                            out_dir=ws.data("corpus") / v, reports=ws.reports("corpus")))
        else:
            src = ws.root / USER_VIDEOS / v
            out.append(Item(id=v, params={"user_video": v},
                            inputs={k: src / f for k, f in (("video", VIDEO_FILE), ("calibration", CALIBRATION_FILE),
                                                            ("prompt", PROMPT_FILE))},
                            out_dir=ws.data("corpus") / v))
    return out


def video_params_plain(cfg: CorpusConfig, video_id: str) -> dict:
    return {"video": to_plain(cfg.videos[video_id]), "render": to_plain(cfg.render), "sim": to_plain(cfg.sim),
            "gt": to_plain(cfg.gt)}


def run_item(cfg: CorpusConfig, item: Item, inputs, out_dir: pathlib.Path) -> ItemResult:
    if isinstance(item.params, dict) and "user_video" in item.params:
        from psag.corpus.user import import_video
        return ItemResult(import_video(inputs["video"].parent, item.id, out_dir))
    return ItemResult(run_video(cfg, item.id, out_dir, reports_dir=item.reports))


def summary(cfg: CorpusConfig, ws: Workspace, results) -> dict:
    """corpus.json (each video's success check; render seconds go to the flow's timings) and the manifest."""
    paths = {v: {k: str(p) for k, p in r.artifacts.items()} for v, r in results.items()}
    write_manifest(paths, ws.data("corpus") / "manifest.parquet")
    return summarize(cfg, paths)


STAGE = Stage(name="corpus", config=CorpusConfig, entry=__name__, items=items, run_item=run_item, summarize=summary)
