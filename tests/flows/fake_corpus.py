"""A small real stage on the port (psag.stage), for testing the generic flow's wiring alone.

Each "video" is a file of bytes derived from its params; a video whose scene is `broken` fails the
way a bad scene spec does (an error naming the video). CALLS records the videos run_item was asked
to render, in order.
"""
import dataclasses
import hashlib
import json
import pathlib
import time

import pyarrow as pa
import pyarrow.parquet as pq

from psag.stage import Item, ItemResult, Stage

RENDER_SECONDS = 0.05
CALLS: list[str] = []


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


def items(cfg, ws):
    return [Item(id=v, params={"width": cfg.width, **dataclasses.asdict(cfg.videos[v])}, inputs={},
                 out_dir=ws.data("corpus") / v) for v in sorted(cfg.videos)]


def run_item(cfg, item, inputs, out_dir: pathlib.Path):
    CALLS.append(item.id)
    video = cfg.videos[item.id]
    if video.scene == "broken":
        raise CorpusError(f"video {item.id}: scene 'broken' has no receptacle")
    time.sleep(RENDER_SECONDS)  # a render that takes a known time
    (out_dir / "video.mp4").write_bytes(frames_bytes(item.id, cfg.width, video))
    (out_dir / "meta.json").write_text(json.dumps({"video": item.id}))
    return ItemResult({"video": out_dir / "video.mp4", "meta": out_dir / "meta.json"})


def summarize(cfg, ws, results):
    pq.write_table(pa.table({"video": sorted(results)}), ws.data("corpus") / "manifest.parquet")
    return {v: {"bytes": pathlib.Path(r.artifacts["video"]).stat().st_size} for v, r in results.items()}


STAGE = Stage(name="corpus", config=FakeCorpusConfig, entry=__name__, items=items, run_item=run_item,
              summarize=summarize)
