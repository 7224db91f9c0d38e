"""The dvc plots data of the depth stage read reports/metrics/depth.json as the depth stage writes
it: one section per perception backend."""
import csv

from psag.report import plots


def _m(before, after):
    return {"before": {"abs_rel": before, "temporal_consistency": 2 * before, "delta1": 0.9},
            "after": {"abs_rel": after, "temporal_consistency": 2 * after, "delta1": 0.95}}


def test_one_backend_gives_one_row_a_video_labelled_by_the_video(tmp_path):
    metrics = {"oracle": {"b_video": _m(0.2, 0.1), "a_video": _m(0.3, 0.15), "mean": {"after.abs_rel": 0.125}}}
    rows = plots.depth_rows(metrics)
    assert [r["video"] for r in rows] == ["a_video", "b_video"]
    assert rows[0]["abs_rel_before"] == 0.3 and rows[0]["abs_rel_after"] == 0.15
    assert rows[1]["temporal_consistency_after"] == 0.2 and rows[1]["backend"] == "oracle"
    path = plots.write_depth(rows, tmp_path / "depth.csv")
    with open(path) as f:
        back = list(csv.DictReader(f))
    assert [float(r["abs_rel_after"]) for r in back] == [0.15, 0.1]


def test_two_backends_keep_their_rows_apart():
    metrics = {"oracle": {"v": _m(0.2, 0.1), "mean": {}}, "learned": {"v": _m(0.4, 0.3), "mean": {}}}
    rows = plots.depth_rows(metrics)
    assert {r["video"]: r["abs_rel_after"] for r in rows} == {"v (learned)": 0.3, "v (oracle)": 0.1}
    assert plots.depth_rows({}) == []
