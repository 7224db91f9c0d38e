"""Same inputs, same bytes, from separate processes with different hash seeds: a graph built from
noisy clouds and written as Parquet, the subtasks picked among simultaneous contact changes, and the
shape library and encoder of the ci profile, and a test scene's segmentation and ICP fits."""
import ast
import hashlib
import json
import os
import pathlib
import subprocess
import sys

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[1]


def in_process(code: str, hash_seed: int, timeout: float = 600) -> str:
    env = dict(os.environ, PYTHONHASHSEED=str(hash_seed), PYTHONPATH=str(ROOT))
    out = subprocess.run([sys.executable, "-c", code], cwd=ROOT, env=env, capture_output=True, text=True,
                         timeout=timeout)
    assert out.returncode == 0, out.stderr[-3000:]
    return out.stdout


def digests(folder: pathlib.Path) -> dict[str, str]:
    return {p.name: hashlib.sha256(p.read_bytes()).hexdigest() for p in sorted(folder.iterdir())}


GRAPH = """
import sys, numpy as np
from psag.contracts import EDGES, NODES, SUBTASKS
from psag.graph import tables
from psag.graph.build import build_graph
from psag.graph.config import GraphConfig
from tests.graph.retriever import exact_retriever
from tests.graph.scenes import cutting_scene, observation
rng = np.random.default_rng(5)
frames = [{k: v + rng.normal(scale=0.001, size=v.shape) for k, v in f.items()} for f in cutting_scene(6)]
g = build_graph(observation(frames), GraphConfig(contact_threshold_m=0.006), exact_retriever(), progress=False)
out = OUT
NODES.write(tables.node_rows(g), out + "/nodes.parquet")
EDGES.write(tables.edge_rows(g), out + "/edges.parquet")
SUBTASKS.write(tables.subtask_rows(g), out + "/subtasks.parquet")
"""


def test_graph_parquet_is_byte_identical_across_processes(tmp_path):
    runs = []
    for seed in (1, 2):
        out = tmp_path / f"run{seed}"
        out.mkdir()
        in_process(GRAPH.replace("OUT", repr(str(out))), seed)
        runs.append(digests(out))
    assert set(runs[0]) == {"nodes.parquet", "edges.parquet", "subtasks.parquet"}
    assert runs[0] == runs[1]


SUBTASKS_CODE = """
from psag.graph.subtasks import split_subtasks
pairs = [frozenset(p) for p in (("right_hand", "knife"), ("board", "knife"), ("board", "cucumber"), ("knife", "cucumber"))]
sets = [frozenset(), frozenset(pairs), frozenset(pairs[2:]), frozenset()]
print([s.label for s in split_subtasks(sets, {}, 1)])
"""


def test_subtask_choice_does_not_follow_the_hash_seed():
    labels = {in_process(SUBTASKS_CODE, seed) for seed in range(4)}
    assert labels == {"['initial', 'board touches cucumber', 'board leaves knife', 'board leaves cucumber']\n"}


SHAPES = """
import pathlib, sys
from psag.config import load_config
from psag.shapes.config import ShapesConfig
from psag.shapes.novelty import reference_specs
from psag.shapes.train import train
cfg = load_config("shapes", ShapesConfig, "params.yaml", "ci")
train(cfg, reference_specs(), pathlib.Path(OUT), progress=False)
"""


def test_ci_shape_library_and_encoder_are_byte_identical_across_processes(tmp_path):
    runs = []
    for seed in (1, 2):
        out = tmp_path / f"run{seed}"
        in_process(SHAPES.replace("OUT", repr(str(out))), seed)
        runs.append(digests(out))
    assert {"library.npz", "encoder.pt", "embeddings.npy", "summary.json"} <= set(runs[0])
    assert runs[0] == runs[1]



TRANSFER_FIT = """
import hashlib, numpy as np
from psag.determinism import pin
pin()   # as the transfer stage's run_item does before each scene
from psag.transfer.scene_model import SegmentConfig, fit_object, segment
from tests.graph.retriever import exact_retriever
from tests.transfer.test_scene_model import _scene
cloud = np.concatenate(_scene(np.random.default_rng(0)))
cfg = SegmentConfig(voxel_m=0.003)
retriever = exact_retriever()
seen = []
for repeat in range(6):
    plane, clusters = segment(cloud, cfg)
    h = hashlib.sha256(plane.tobytes())
    for c in clusters:
        fit = fit_object(c, retriever, cfg, rest=plane)
        h.update(c.tobytes()); h.update(np.asarray(fit.T).tobytes()); h.update(np.asarray(fit.model).tobytes())
    seen.append(f"{len(clusters)} {h.hexdigest()}")
print(sorted(set(seen)))
"""


def test_transfer_scene_fit_is_the_same_on_every_call_and_in_every_process():
    """The test scene's segmentation and ICP fits. Unpinned, open3d's threaded reductions gave 3
    distinct results in 8 identical calls of one process here (and two default runs' transfer
    outputs differed in the last digits) before the stage pinned them."""
    runs = {in_process(TRANSFER_FIT, seed) for seed in (1, 2)}
    assert len(runs) == 1, runs
    (digests_of_run,) = ast.literal_eval(next(iter(runs)))
    assert digests_of_run.startswith("3 ")
