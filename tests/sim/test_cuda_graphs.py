"""CUDA graph replay against launching kernel by kernel: same states, wrenches and gradients.

On a CUDA device the real graphs are compared. Everywhere, a stand-in for warp's capture checks
the simulator's side of it on the CPU: as in CUDA, "capture" runs nothing but records the launches
and memsets (and the tape records the launches), and every "graph launch" replays exactly those
calls with the arguments they had. A value baked into a graph that should change from one replay
to the next (a substep's row, a segment's boxes, a host-side copy inside a captured body) then
shows up as a difference."""
import inspect

import numpy as np
import pytest

import psag.sim as sim
from psag.sim.init import ensure_warp

ensure_warp()
import warp as wp  # noqa: E402

T, SUBSTEPS = 4, 10


def _scene():
    cfg = sim.SimConfig(box_lo=(0, 0, 0), box_hi=(0.2, 0.2, 0.2), res=20, dt=2e-4, substeps=SUBSTEPS)
    dough = sim.ParticleBody.fill("dough", sim.material("dough"), [sim.Shape.box((0.03, 0.03, 0.02))],
                                  pos=(0.1, 0.1, 0.05), spacing=cfg.dx / 2, seed=1)
    knife = sim.Collider("knife", [sim.Shape.box((0.002, 0.05, 0.03))], pos=(0.1, 0.1, 0.1), friction=0.3)
    return sim.Scene(cfg, [dough], [knife])


TWISTS = np.zeros((T, 1, 6))
TWISTS[:, 0, 0], TWISTS[:, 0, 2] = 0.05, -0.5  # the knife enters the dough while moving sideways


def _run(device: str, graphs: bool):
    out = []
    for grad in (False, True):
        s = sim.Simulator(_scene(), device=device, cuda_graphs=graphs)
        if graphs and not s.cuda_graphs:  # the CPU stand-in: force the graph path
            s.cuda_graphs = True
        r = s.rollout(TWISTS, grad=grad, segment=15, record=[1, T - 1])  # segments cut through action steps
        w = np.random.default_rng(0).normal(size=(s.n, 3)).astype(np.float32)
        out.append((r, s.backward(r, {T - 1: {"x": w}, 1: {"v": w}}) if grad else None))
    return out


class _FakeGraph:
    def __init__(self, ops):
        self.ops, self.launched = ops, 0


def _runtime():
    try:
        from warp._src.context import runtime
    except ImportError:  # warp before 1.10
        from warp.context import runtime
    return runtime


@pytest.fixture
def fake_capture(monkeypatch):
    """warp's capture API, emulated on the CPU (see the module docstring)."""
    state = {"ops": None, "graphs": []}
    launch, zero = wp.launch, wp.array.zero_

    signature = inspect.signature(launch)

    def fake_launch(*a, **k):
        if state["ops"] is None:
            return launch(*a, **k)
        state["ops"].append(lambda: launch(*a, **{**k, "record_tape": False}))
        tape = _runtime().tape
        if tape is not None and k.get("record_tape", True):
            b = signature.bind(*a, **k).arguments
            tape.record_launch(b["kernel"], b["dim"], b.get("max_blocks", 0), b.get("inputs", []),
                               b.get("outputs", []), b.get("device"))

    def fake_zero(self):
        if state["ops"] is None:
            return zero(self)
        state["ops"].append(lambda: zero(self))

    def begin(device=None, stream=None, force_module_load=None, external=False):
        state["ops"] = []

    def end(device=None, stream=None):
        g = _FakeGraph(state["ops"])
        state["ops"] = None
        state["graphs"].append(g)
        return g

    def replay(graph, stream=None):
        graph.launched += 1
        for op in graph.ops:
            op()

    monkeypatch.setattr(wp, "launch", fake_launch)
    monkeypatch.setattr(wp.array, "zero_", fake_zero)
    for name, fn in (("capture_begin", begin), ("capture_end", end), ("capture_launch", replay)):
        monkeypatch.setattr(wp, name, fn)
    return state


def _compare(with_graphs, without, exact: bool):
    (p1, _), (r1, g1) = with_graphs
    (p0, _), (r0, g0) = without
    close = (lambda a, b, **k: np.testing.assert_array_equal(a, b)) if exact else np.testing.assert_allclose
    for k in (1, T - 1):
        close(p1.states[k].x, p0.states[k].x, atol=1e-5)
        close(r1.states[k].x, r0.states[k].x, atol=1e-5)
    assert np.abs(p0.wrench[:, 0, 2]).max() > 0.1  # the knife loads the dough
    close(p1.wrench, p0.wrench, rtol=1e-3, atol=1e-3 * np.abs(p0.wrench).max())
    close(g1.twists, g0.twists, rtol=1e-3, atol=1e-3 * np.abs(g0.twists).max())
    close(g1.initial_state["x"], g0.initial_state["x"], rtol=1e-3, atol=1e-3 * np.abs(g0.initial_state["x"]).max())


@pytest.mark.skipif(not wp.is_cpu_available(), reason="this warp has no CPU device")
def test_graph_path_replays_what_it_captured_on_cpu(fake_capture):
    with_graphs = _run("cpu", True)
    # step(), the grad rollout's runs between checkpoints and the backward's segments: some graphs
    # were replayed more than once, so what changes between replays really lives on the device
    graphs = fake_capture["graphs"]
    assert len(graphs) >= 4 and max(g.launched for g in graphs) > 1 and all(g.ops for g in graphs)
    _compare(with_graphs, _run("cpu", False), exact=True)


@pytest.mark.skipif(not wp.get_cuda_device_count(), reason="no CUDA device")
def test_graph_replay_matches_kernel_launches_on_cuda():
    # GPU atomics add in no fixed order, so two runs of either kind differ in the last bits
    _compare(_run("cuda:0", True), _run("cuda:0", False), exact=False)
