"""The corpus manifest is the same bytes wherever the checkout lies (its paths are relative to it)."""
import json
import pathlib

from psag.corpus.stage import MANIFEST, write_manifest


def _corpus(root: pathlib.Path) -> dict[str, dict]:
    out = {}
    for video in ("roll", "pour"):
        d = root / "data" / "corpus" / video
        d.mkdir(parents=True)
        meta = {"task": video, "scene": f"{video}.yaml", "frames": 3, "fps": 10.0, "width": 8, "height": 6,
                "success": {"success": True}}
        (d / "meta.json").write_text(json.dumps(meta))
        out[video] = {"meta": str(d / "meta.json"), "video": str(d / "video.mp4"), "gt": str(d / "gt.zarr")}
    return out


def test_two_checkouts_at_different_places_write_the_same_manifest(tmp_path):
    manifests = []
    for place in ("a/deep/checkout", "b"):
        root = tmp_path / place
        path = root / "data" / "corpus" / "manifest.parquet"
        write_manifest(_corpus(root), path)
        manifests.append(path)
    assert manifests[0].read_bytes() == manifests[1].read_bytes()
    rows = MANIFEST.read(manifests[1]).to_pylist()
    assert [r["video"] for r in rows] == ["pour", "roll"]
    # each path, taken from the manifest's folder, is the video's file
    assert all((manifests[1].parent / r["meta_path"]).resolve() == (tmp_path / "b/data/corpus" / r["video"] / "meta.json")
               for r in rows)
    assert rows[0]["dir"] == "pour" and rows[0]["video_path"] == "pour/video.mp4"
