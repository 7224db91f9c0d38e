"""What a user gives for a video (the video file, calibration.yaml, prompt.txt) is read from those
files alone, and every bad one is an error naming the file and the problem; `psag ingest` files a
good video and refuses a bad one."""
import json
import pathlib
import re

import cv2
import numpy as np
import pytest
import yaml

from psag.cli import main
from psag.corpus.calibration import read_calibration, write_calibration
from psag.corpus.errors import CorpusError
from psag.corpus.objects import KINDS
from psag.corpus.prompt import VOCABULARY, check_prompt, parse_prompt
from psag.corpus.reader import CorpusVideo, corpus_videos
from psag.corpus.scene import load_spec
from psag.corpus.user import import_video, ingest
from psag.stage import Workspace

K = np.array([[100.0, 0.0, 32.0], [0.0, 101.0, 24.0], [0.0, 0.0, 1.0]])


def write_video(path: pathlib.Path, frames: int = 4, size=(64, 48), fps: float = 10.0, fourcc: str = "mp4v"):
    w, h = size
    writer = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*fourcc), fps, (w, h))
    rng = np.random.default_rng(0)
    for _ in range(frames):
        writer.write(rng.integers(0, 255, (h, w, 3), dtype=np.uint8))
    writer.release()
    return path


def test_calibration_round_trips_and_takes_fx_fy_cx_cy(tmp_path):
    c = read_calibration(write_calibration(tmp_path / "a.yaml", K, 64, 48))
    assert np.array_equal(c.K, K) and (c.width, c.height) == (64, 48)
    (tmp_path / "b.yaml").write_text(yaml.safe_dump({"width": 64, "height": 48, "fx": 100, "fy": 101, "cx": 32, "cy": 24}))
    assert np.array_equal(read_calibration(tmp_path / "b.yaml").K, K)


@pytest.mark.parametrize("doc, problem", [
    ("width: 64\nheight: 48\n", "no intrinsics"),
    ("width: 64\nheight: 48\nK: [[1, 0], [0, 1]]\n", "3x3 matrix"),
    ("width: 64\nheight: 48\nK: [[0, 0, 32], [0, 100, 24], [0, 0, 1]]\n", "fx, fy > 0"),
    ("height: 48\nfx: 1\nfy: 1\ncx: 1\ncy: 1\n", "'width' must be a positive whole number"),
    ("[1, 2\n", "not a readable YAML file"),
    ("- 1\n- 2\n", "expected a mapping"),
])
def test_a_bad_calibration_names_the_file_and_the_problem(tmp_path, doc, problem):
    (tmp_path / "K.yaml").write_text(doc)
    with pytest.raises(CorpusError, match=r"K\.yaml: .*" + problem):
        read_calibration(tmp_path / "K.yaml")


def test_the_vocabulary_is_the_corpus_generators_kinds_and_the_hand():
    assert VOCABULARY == tuple(sorted(set(KINDS) | {"hand"}))


def test_prompts_parse_and_need_a_known_category_and_the_hand():
    assert parse_prompt("Knife. avocado,hand;  \nknife.") == ("knife", "avocado", "hand")
    assert check_prompt("knife. avocado. hand.", "p") == ("knife", "avocado", "hand")
    with pytest.raises(CorpusError, match="p: the prompt 'spoon. fork.' names no known category"):
        check_prompt("spoon. fork.", "p")
    with pytest.raises(CorpusError, match=r"unknown categories \['spoon'\]"):
        check_prompt("knife. spoon. hand.", "p")
    with pytest.raises(CorpusError, match="does not name the 'hand'"):
        check_prompt("knife. avocado.", "p")
    with pytest.raises(CorpusError, match="names no object category"):
        check_prompt(" . ; ", "p")


@pytest.mark.parametrize("scene, expected", [
    # the objects the task involves and the work surface; no pit (hidden), no apple / mug (distractors)
    ("cutting_avocado", {"table", "avocado", "hand", "knife"}),
    ("pouring_liquid", {"table", "cup", "carton", "liquid", "hand"}),
    ("rolling_dough", {"table", "board", "dough", "rolling_pin", "hand"}),
])
def test_a_rendered_videos_prompt_is_what_a_person_would_type(scene, expected):
    assert set(parse_prompt(load_spec(scene, "v").detection_prompt())) == expected


def test_a_corpus_video_reads_calibration_prompt_and_timing_from_its_files_alone(tmp_path):
    d = tmp_path / "v"
    d.mkdir()
    write_video(d / "video.mp4", frames=5, fps=8.0)
    write_calibration(d / "calibration.yaml", K, 64, 48)
    (d / "prompt.txt").write_text("knife. hand.\n")
    v = CorpusVideo(d)
    assert not v.has_ground_truth
    assert np.array_equal(v.calibration().K, K) and v.prompt == "knife. hand."
    assert v.frame_count() == 5 and v.fps() == pytest.approx(8.0) and np.allclose(v.times(), np.arange(5) / 8.0)
    (d / "prompt.txt").unlink()
    with pytest.raises(CorpusError, match=r"video 'v': .*prompt.txt: no prompt file"):
        v.prompt


@pytest.fixture
def user_files(tmp_path):
    src = tmp_path / "in"
    src.mkdir()
    video = write_video(src / "my_cut.avi", frames=6, fourcc="MJPG")
    write_calibration(src / "K.yaml", K, 64, 48)
    return video, src / "K.yaml"


def test_ingest_files_a_video_and_the_corpus_stage_imports_it_without_ground_truth(tmp_path, user_files):
    video, calib = user_files
    root = tmp_path / "work"
    dest = ingest(video, "knife. avocado. hand.", calib, root)
    assert dest == root / "videos" / "my_cut"
    assert sorted(p.name for p in dest.iterdir()) == ["calibration.yaml", "prompt.txt", "video.mp4"]
    assert CorpusVideo(dest).frame_count() == 6         # re-encoded as MP4, every frame kept
    params = tmp_path / "params.yaml"
    params.write_text("corpus: {videos: {rolling_dough: {scene: rolling_dough}}}\n")
    assert corpus_videos(Workspace(root, params)) == ["my_cut", "rolling_dough"]
    paths = import_video(dest, "my_cut", root / "data" / "corpus" / "my_cut")
    meta = json.loads(pathlib.Path(paths["meta"]).read_text())
    assert meta["ground_truth"] is False and meta["frames"] == 6 and (meta["width"], meta["height"]) == (64, 48)
    v = CorpusVideo(root / "data" / "corpus" / "my_cut")
    assert not v.has_ground_truth and v.prompt == "knife. avocado. hand." and np.array_equal(v.calibration().K, K)
    with pytest.raises(CorpusError, match="'my_cut' is taken"):
        ingest(video, "knife. hand.", calib, root)
    with pytest.raises(CorpusError, match="'rolling_dough' is taken .*corpus.videos"):
        ingest(video, "knife. hand.", calib, root, name="rolling_dough", taken={"rolling_dough"})


def test_ingest_refuses_bad_input_naming_the_file(tmp_path, user_files, capsys):
    video, calib = user_files
    root = tmp_path / "work"
    (tmp_path / "notes.mp4").write_text("shopping list: avocado, knife\n" * 20)
    empty = write_video(tmp_path / "empty.mp4", frames=0)
    small = tmp_path / "small.yaml"
    write_calibration(small, K, 32, 24)
    cases = [
        (["ingest", str(tmp_path / "notes.mp4")], r"notes\.mp4: not a video"),
        (["ingest", str(empty)], r"empty\.mp4: (the video has no frames|not a video)"),
        (["ingest", str(video), "--prompt", "spoon. fork."], r"my_cut\.avi \(prompt\): .*names no known category"),
        (["ingest", str(video), "--intrinsics", str(small)], r"my_cut\.avi: the video is 64x48 px, its calibration is for 32x24"),
        (["ingest", str(video), "--name", "../up"], r"video id '\.\./up'"),
    ]
    for argv, message in cases:
        args = {"--prompt": "knife. hand.", "--intrinsics": str(calib), "--root": str(root)}
        for k, v in zip(argv[2::2], argv[3::2]):
            args[k] = v
        code = main(argv[:2] + [x for kv in args.items() for x in kv])
        err = capsys.readouterr().err
        assert code == 2 and re.search(message, err), (argv, code, err)
    assert not (root / "videos").exists() or not any((root / "videos").iterdir())   # nothing filed
    assert main(["ingest", str(video), "--prompt", "knife. hand.", "--intrinsics", str(calib), "--root", str(root)]) == 0


def test_a_bad_folder_put_under_videos_by_hand_fails_its_import_alone(tmp_path, user_files):
    video, calib = user_files
    root = tmp_path / "work"
    good = ingest(video, "knife. hand.", calib, root, name="good")
    bad = ingest(video, "knife. hand.", calib, root, name="bad")
    (bad / "prompt.txt").write_text("spoon.\n")
    with pytest.raises(CorpusError, match=r"video 'bad': .*bad/video.mp4 \(prompt\): the prompt 'spoon.' names no known"):
        import_video(bad, "bad", tmp_path / "out" / "bad")
    assert import_video(good, "good", tmp_path / "out" / "good")["meta"]
