"""The generic stage flow, the batch flow and `psag run` wired to a small real stage (fake_corpus)."""
import json
import textwrap

import pyarrow.parquet as pq
import pytest

from flows import batch, stage_flow as generic
from flows.cached import StageFailed
from psag import cli, stages
from psag.stage import StageError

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
    fake_corpus.CALLS.clear()
    monkeypatch.setenv("PSAG_DASK", "off")   # CALLS is read in this process (tests/flows/test_engine.py: Dask)
    monkeypatch.setattr(stages, "PIPELINE", {"corpus": "tests.flows.fake_corpus"})
    root = tmp_path / "work"
    real = generic.workspace
    monkeypatch.setattr(generic, "workspace", lambda params, profile, _root: real(params, profile, root))

    def params(cut_scene="cutting"):
        path = tmp_path / "params.yaml"
        path.write_text(textwrap.dedent(PARAMS % cut_scene))
        return str(path)

    return fake_corpus.CALLS, root, params


def run(**kw):
    return generic.stage_flow(fake_corpus.STAGE)(**kw)


def test_failing_video_is_reported_after_the_others(fake):
    calls, root, params = fake
    with pytest.raises(StageFailed) as err:
        run(params_path=params("broken"))
    assert err.value.failed.keys() == {"cut"} and "scene 'broken' has no receptacle" in str(err.value)
    # the message lists every item with its status
    assert "corpus:pour: computed" in str(err.value) and "corpus:cut: failed" in str(err.value)
    assert calls == ["cut", "pour", "roll"]
    assert (root / "data/corpus/pour/video.mp4").is_file() and (root / "data/corpus/roll/video.mp4").is_file()
    assert not (root / "data/corpus/cut").exists()  # nothing of the failed item was swapped in
    # manifest and metrics cover the videos that were done
    assert pq.read_table(root / "data/corpus/manifest.parquet").column("video").to_pylist() == ["pour", "roll"]
    metrics = json.loads((root / "reports/metrics/corpus.json").read_text())
    assert set(metrics) == {"pour", "roll"}
    # fixing the scene renders that video only
    calls.clear()
    outcome = run(params_path=params())
    assert calls == ["cut"] and sorted(outcome.cached) == ["pour", "roll"]
    assert pq.read_table(root / "data/corpus/manifest.parquet").column("video").to_pylist() == ["cut", "pour", "roll"]


def test_a_failing_rerun_leaves_the_last_good_output(fake, tmp_path):
    calls, root, params = fake
    run(params_path=params())
    good = (root / "data/corpus/cut/video.mp4").read_bytes()
    with pytest.raises(StageFailed):
        run(params_path=params("broken"))
    assert (root / "data/corpus/cut/video.mp4").read_bytes() == good
    assert sorted(p.name for p in (root / "data/corpus").iterdir()) == ["cut", "manifest.parquet", "pour", "roll"]


def test_profile_change_recomputes_the_videos_whose_slice_changed(fake):
    calls, root, params = fake
    run(params_path=params())
    calls.clear()
    # ci changes `width` (every video's slice) and roll's `seconds`
    run(params_path=params(), profile="ci")
    assert calls == ["cut", "pour", "roll"]
    video = fake_corpus.FakeVideo(scene="rolling", seconds=0.5)
    assert (root / "data/corpus/roll/video.mp4").read_bytes() == fake_corpus.frames_bytes("roll", 8, video)
    calls.clear()
    outcome = run(params_path=params(), profile="ci")
    assert calls == [] and sorted(outcome.cached) == ["cut", "pour", "roll"]


def test_render_seconds_live_in_the_cached_record_and_the_timings_not_in_data_or_metrics(fake):
    calls, root, params = fake
    run(params_path=params())
    timings = json.loads((root / "reports/bench/timings/corpus.json").read_text())
    meta = (root / "data/corpus/roll/meta.json").read_bytes()
    assert sorted(timings) == ["cut", "pour", "roll"]
    assert all(timings[v]["seconds"] >= fake_corpus.RENDER_SECONDS for v in timings)
    metrics = (root / "reports/metrics/corpus.json").read_text()
    assert "seconds" not in metrics  # `dvc metrics diff` compares results, not how long they took
    calls.clear()
    run(params_path=params())
    assert calls == []
    # a cached video reports the seconds of its render, not of the cache lookup
    assert json.loads((root / "reports/bench/timings/corpus.json").read_text()) == timings
    assert (root / "reports/metrics/corpus.json").read_text() == metrics
    assert (root / "data/corpus/roll/meta.json").read_bytes() == meta


def test_subset_run_leaves_manifest_alone_and_unknown_video_is_named(fake):
    calls, root, params = fake
    run(params_path=params())
    manifest = (root / "data/corpus/manifest.parquet").read_bytes()
    (root / "data/corpus/pour/video.mp4").unlink()
    calls.clear()
    run(params_path=params(), videos=["pour"])
    assert calls == ["pour"] and (root / "data/corpus/manifest.parquet").read_bytes() == manifest
    with pytest.raises(StageError, match="unknown video 'boil'"):
        generic.check(fake_corpus.STAGE, params_path=params(), videos=["boil"])


def test_empty_corpus_is_an_error_before_anything_runs(fake, tmp_path):
    path = tmp_path / "empty.yaml"
    path.write_text("corpus: {videos: {}}\n")
    with pytest.raises(StageError, match="no items"):
        generic.check(fake_corpus.STAGE, params_path=str(path))


def test_cli_and_batch_exit_codes(fake, capsys):
    calls, root, params = fake
    assert cli.main(["run", "corpus", "--params", params("broken")]) == 1
    assert "corpus:cut: failed: CorpusError: video cut: scene 'broken'" in capsys.readouterr().err
    assert cli.main(["run", "corpus", "--params", params(), "--video", "cut"]) == 0
    assert cli.main(["run", "corpus", "--params", params(), "--profile", "gpu"]) == 2
    assert "unknown profile 'gpu'" in capsys.readouterr().err
    # the batch flow runs every registered stage (here: corpus alone); all videos are cached by now
    calls.clear()
    summaries = batch.batch_flow(params_path=params())
    assert calls == [] and "3 done (3 cached, 0 computed)" in summaries["corpus"]
    with pytest.raises(batch.BatchFailed, match="corpus"):
        batch.batch_flow(params_path=params("broken"))
