"""A small real corpus stage with the psag.corpus interface, for testing the flow wiring alone.

Each "video" is a file of bytes derived from its params; a video whose scene is `broken` fails
the way a bad scene spec does (CorpusError naming the video).
"""
import dataclasses
import hashlib
import json
import pathlib
import time
import types

import pyarrow as pa
import pyarrow.parquet as pq


RENDER_SECONDS = 0.05


class CorpusError(ValueError):
    pass


@dataclasses.dataclass(frozen=True)
class FakeVideo:
    scene: str
    seconds: float = 1.0


@dataclasses.dataclass(frozen=True)
class FakeCorpusConfig:
    videos: dict[str, FakeVideo] = dataclasses.field(default_factory=dict)
    width: int = 32


def frames_bytes(video_id, width, video):
    return hashlib.sha256(f"{video_id}:{width}:{video.scene}:{video.seconds}".encode()).digest() * width


def make_module(calls):
    def list_videos(cfg):
        return sorted(cfg.videos)

    def video_params(cfg, video_id):
        return {"width": cfg.width, **dataclasses.asdict(cfg.videos[video_id])}

    def run_video(cfg, video_id, out_dir: pathlib.Path):
        calls.append(video_id)
        video = cfg.videos[video_id]
        if video.scene == "broken":
            raise CorpusError(f"video {video_id}: scene 'broken' has no receptacle")
        time.sleep(RENDER_SECONDS)  # a render that takes a known time
        (out_dir / "video.mp4").write_bytes(frames_bytes(video_id, cfg.width, video))
        (out_dir / "meta.json").write_text(json.dumps({"video": video_id}))
        return {"video": str(out_dir / "video.mp4"), "meta": str(out_dir / "meta.json")}

    def summarize(cfg, results):
        return {v: {"bytes": pathlib.Path(r["video"]).stat().st_size} for v, r in results.items()}

    def write_manifest(results, path):
        pathlib.Path(path).parent.mkdir(parents=True, exist_ok=True)
        pq.write_table(pa.table({"video": sorted(results)}), path)

    return types.SimpleNamespace(CorpusConfig=FakeCorpusConfig, CorpusError=CorpusError,
                                 list_videos=list_videos, video_params=video_params,
                                 run_video=run_video, summarize=summarize, write_manifest=write_manifest)
