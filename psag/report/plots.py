"""Data files of `dvc plots` (dvc.yaml's top-level plots), so `dvc plots diff` compares parameter
versions as pictures: the Eq. 1 loss curves per video (from the ground stage's losses.parquet) and
the depth stage's metrics per video (reports/metrics/depth.json). Plain CSV, fixed column order and
float repr: the same inputs give the same bytes."""
from __future__ import annotations

import csv
import io
import pathlib

from psag.contracts import write_text

LOSS_COLUMNS = ("step", "subtask", "iteration", "total", "C", "separation", "D", "E")
DEPTH_METRICS = ("abs_rel", "temporal_consistency", "delta1")


def _csv(rows: list[dict], columns: tuple[str, ...]) -> str:
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=list(columns), lineterminator="\n")
    w.writeheader()
    w.writerows(rows)
    return buf.getvalue()


def loss_rows(losses_parquet: pathlib.Path) -> list[dict]:
    """One row per Adam step of every optimised subtask, numbered in order (`step`, the plot's x)."""
    from psag.ground.tables import LOSSES

    table = LOSSES.read(losses_parquet).to_pylist()
    table.sort(key=lambda r: (r["subtask"], r["iteration"]))
    return [{"step": i, **{k: r[k] for k in LOSS_COLUMNS[1:]}} for i, r in enumerate(table)]


def write_losses_of(video: str, rows: list[dict], out_dir: pathlib.Path) -> pathlib.Path:
    """out_dir/<video>.csv: one file per video (dvc.yaml plots the folder, one plot a file)."""
    return write_text(out_dir / f"{video}.csv", _csv(rows, LOSS_COLUMNS))


def depth_rows(depth_metrics: dict) -> list[dict]:
    """One row per video of every backend section in reports/metrics/depth.json ({backend: {video:
    metrics, "mean": ...}}, as the depth stage writes it). With more than one backend a row's label
    names its backend too, so the plots' y axis keeps them apart."""
    sections = {b: s for b, s in sorted(depth_metrics.items()) if isinstance(s, dict)}
    rows = []
    for backend, section in sections.items():
        for video, m in sorted(section.items()):
            if not (isinstance(m, dict) and "before" in m and "after" in m):
                continue   # the section's "mean"
            label = video if len(sections) == 1 else f"{video} ({backend})"
            row = {"video": label, "backend": backend}
            for key in DEPTH_METRICS:
                row[f"{key}_before"], row[f"{key}_after"] = m["before"].get(key), m["after"].get(key)
            rows.append(row)
    return rows


def write_depth(rows: list[dict], path: pathlib.Path) -> pathlib.Path:
    columns = ("video", "backend") + tuple(f"{k}_{w}" for k in DEPTH_METRICS for w in ("before", "after"))
    return write_text(path, _csv(rows, columns))
