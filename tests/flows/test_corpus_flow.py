"""The corpus flow, the batch flow and `psag run` wired to a small real corpus stage (fake_corpus)."""
import json
import sys
import textwrap

import pyarrow.parquet as pq
import pytest

import psag
from flows import batch, corpus as corpus_flow
from flows.cached import StageFailed
from psag import cli

from tests.flows import fake_corpus

pytestmark = pytest.mark.usefixtures("prefect_server")


PARAMS = """
    profile: default
    corpus:
      videos:
        pour: {scene: pouring}
        roll: {scene: rolling}
        cut: {scene: %s}
    profiles:
      default: {corpus: {}}
      ci: {corpus: {width: 8, videos: {roll: {seconds: 0.5}}}}
"""


@pytest.fixture
def fake(monkeypatch, tmp_path):
    calls = []
    module = fake_corpus.make_module(calls)
    monkeypatch.setitem(sys.modules, "psag.corpus", module)
    monkeypatch.setattr(psag, "corpus", module, raising=False)
    root = tmp_path / "work"

    def params(cut_scene="cutting"):
        path = tmp_path / "params.yaml"
        path.write_text(textwrap.dedent(PARAMS % cut_scene))
        return str(path)

    return calls, root, params


def test_failing_video_is_reported_after_the_others(fake):
    calls, root, params = fake
    with pytest.raises(StageFailed) as err:
        corpus_flow.stage_flow(params_path=params("broken"), root=str(root))
    assert err.value.failed.keys() == {"cut"} and "scene 'broken' has no receptacle" in str(err.value)
    assert calls == ["cut", "pour", "roll"]
    assert (root / "data/corpus/pour/video.mp4").is_file() and (root / "data/corpus/roll/video.mp4").is_file()
    # manifest and metrics cover the videos that were done
    assert pq.read_table(root / "data/corpus/manifest.parquet").column("video").to_pylist() == ["pour", "roll"]
    metrics = json.loads((root / "reports/metrics/corpus.json").read_text())
    assert set(metrics) == {"pour", "roll"}
    # fixing the scene renders that video only
    calls.clear()
    outcome = corpus_flow.stage_flow(params_path=params(), root=str(root))
    assert calls == ["cut"] and sorted(outcome.cached) == ["pour", "roll"]
    assert pq.read_table(root / "data/corpus/manifest.parquet").column("video").to_pylist() == ["cut", "pour", "roll"]


def test_profile_change_recomputes_the_videos_whose_slice_changed(fake):
    calls, root, params = fake
    corpus_flow.stage_flow(params_path=params(), root=str(root))
    calls.clear()
    # ci changes `width` (every video's slice) and roll's `seconds`
    corpus_flow.stage_flow(params_path=params(), root=str(root), profile="ci")
    assert calls == ["cut", "pour", "roll"]
    video = fake_corpus.FakeVideo(scene="rolling", seconds=0.5)
    assert (root / "data/corpus/roll/video.mp4").read_bytes() == fake_corpus.frames_bytes("roll", 8, video)
    calls.clear()
    outcome = corpus_flow.stage_flow(params_path=params(), root=str(root), profile="ci")
    assert calls == [] and sorted(outcome.cached) == ["cut", "pour", "roll"]


def test_render_seconds_live_in_the_cached_record_not_in_the_data(fake):
    calls, root, params = fake
    corpus_flow.stage_flow(params_path=params(), root=str(root))
    first = json.loads((root / "reports/metrics/corpus.json").read_text())
    meta = (root / "data/corpus/roll/meta.json").read_bytes()
    assert all(first[v]["render_seconds"] >= fake_corpus.RENDER_SECONDS for v in ("cut", "pour", "roll"))
    calls.clear()
    corpus_flow.stage_flow(params_path=params(), root=str(root))
    assert calls == []
    # a cached video reports the seconds of its render, not of the cache lookup
    assert json.loads((root / "reports/metrics/corpus.json").read_text()) == first
    assert (root / "data/corpus/roll/meta.json").read_bytes() == meta


def test_subset_run_leaves_manifest_alone_and_unknown_video_is_named(fake):
    calls, root, params = fake
    corpus_flow.stage_flow(params_path=params(), root=str(root))
    manifest = (root / "data/corpus/manifest.parquet").read_bytes()
    (root / "data/corpus/pour/video.mp4").unlink()
    calls.clear()
    corpus_flow.stage_flow(params_path=params(), root=str(root), videos=["pour"])
    assert calls == ["pour"] and (root / "data/corpus/manifest.parquet").read_bytes() == manifest
    with pytest.raises(ValueError, match="unknown video 'boil'"):
        corpus_flow.stage_flow(params_path=params(), root=str(root), videos=["boil"])


def test_cli_and_batch_exit_codes(fake, monkeypatch, capsys):
    calls, root, params = fake
    real = batch.stage_flow_of
    monkeypatch.setattr(batch, "stage_flow_of", lambda s: (
        lambda **kw: real(s)(**{**kw, "root": str(root)})))
    assert cli.main(["run", "corpus", "--params", params("broken")]) == 1
    assert "cut: CorpusError: video cut: scene 'broken'" in capsys.readouterr().err
    assert cli.main(["run", "corpus", "--params", params(), "--video", "cut"]) == 0
    assert cli.main(["run", "corpus", "--params", params(), "--profile", "gpu"]) == 2
    assert "unknown profile 'gpu'" in capsys.readouterr().err
    # the batch flow runs every existing stage (here: corpus alone); all videos are cached by now
    monkeypatch.setattr(batch, "available_stages", lambda: ["corpus"])
    calls.clear()
    summaries = batch.batch_flow(params_path=params(), root=str(root))
    assert calls == [] and "3 done (3 cached, 0 computed)" in summaries["corpus"]
    with pytest.raises(batch.BatchFailed, match="corpus"):
        batch.batch_flow(params_path=params("broken"), root=str(root))
