"""The backward's checkpoint spacing: ground.segment on the CPU; whole action steps under CUDA graphs."""
from types import SimpleNamespace

from psag.ground.optimize import checkpoint_segment


def _sim(substeps, graphs):
    return SimpleNamespace(cuda_graphs=graphs, cfg=SimpleNamespace(substeps=substeps))


def test_cpu_keeps_the_configured_segment():
    assert checkpoint_segment(64, _sim(25, False)) == 64
    assert checkpoint_segment(7, _sim(25, False)) == 7


def test_cuda_graphs_round_to_whole_action_steps():
    assert checkpoint_segment(64, _sim(25, True)) == 75       # 2.56 steps -> 3
    assert checkpoint_segment(32, _sim(25, True)) == 25       # 1.28 -> 1
    assert checkpoint_segment(50, _sim(25, True)) == 50
    assert checkpoint_segment(5, _sim(25, True)) == 25        # never below one step
    assert checkpoint_segment(64, _sim(13, True)) == 65       # 4.9 -> 5
