"""The hand-written reverses of p2g, g2p and the grid pass outside the colliders' reach
(psag/sim/adjoints.py) against warp's generated adjoints of the same kernels
(Simulator(adjoints="warp")), on small CPU scenes.

The two paths sum the same terms in another order, so they differ by float32 rounding, which the
backward then carries through the SVDs of the plastic returns. How much that is depends on the
scene, so the yardstick is measured, not assumed: warp's own gradients of the same scene with the
particles stored in reverse order (every atomic sum then adds in another order). The hand path
must be as close to warp's as warp's is to itself under that reordering (and, where the
material has no SVD, close to 1e-5)."""
import numpy as np
import pytest

import psag.sim as sim

T, SUBSTEPS = 3, 10


def _scene(material: str, reverse: bool, knife: bool, walls: bool = False):
    cfg = sim.SimConfig(box_lo=(0, 0, 0), box_hi=(0.2, 0.2, 0.2), res=20, dt=2e-4, substeps=SUBSTEPS)
    # walls: the block thrown against the floor and the -x wall, under a small press whose reach box
    # leaves those wall nodes out (where the grid pass's adjoint is the hand-written one)
    pos, vel = ((0.062, 0.1, 0.062), (-0.3, 0.2, -0.3)) if walls else ((0.1, 0.1, 0.05), (0.0, 0.0, 0.0))
    half = (0.03, 0.03, 0.03) if walls else (0.03, 0.03, 0.02)
    block = sim.ParticleBody.fill("b", sim.material(material), [sim.Shape.box(half)],
                                  pos=pos, spacing=cfg.dx / 2, seed=1)
    pts = block.points[::-1].copy() if reverse else block.points
    body = sim.ParticleBody("b", block.material, pts, velocity=vel, particle_volume=(cfg.dx / 2) ** 3)
    press = ((0.02, 0.02, 0.01), (0.07, 0.1, 0.105)) if walls else ((0.05, 0.05, 0.03), (0.1, 0.1, 0.095))
    tools = [sim.Collider("press", [sim.Shape.box(press[0])], pos=press[1], friction=0.3, push_out=False)]
    if knife:  # a blade with push-out: g2p's outputs are then the push-out's intermediate stages
        blade = ((0.002, 0.02, 0.01), (0.08, 0.1, 0.105)) if walls else ((0.002, 0.05, 0.03), (0.08, 0.1, 0.09))
        tools.append(sim.Collider("knife", [sim.Shape.box(blade[0])], pos=blade[1], friction=0.3))
    return sim.Scene(cfg, [body], tools)


def _gradients(material: str, adjoints: str, reverse: bool = False, knife: bool = False, walls: bool = False):
    s = sim.Simulator(_scene(material, reverse, knife, walls), adjoints=adjoints)
    tw = np.zeros((T, len(s.tool_names), 6))
    tw[:, :, 0], tw[:, :, 2] = 0.05, -0.5  # down into the block while sliding: contact and yield
    if walls:  # some particles' nodes lie in a wall layer and outside every reach box
        boxes = s._reach_boxes(s._pose_host, s._twist_table(tw[0]))
        node = ((s._initial["x"] - np.asarray(s.cfg.box_lo)) / s.dx - 0.5).astype(int)  # base nodes
        in_wall = (node[:, 2] < s.cfg.bound) | (node[:, 0] < s.cfg.bound)
        outside = np.all([np.any((node < b[:3]) | (node > b[3:]), axis=1) for b in boxes], axis=0)
        assert np.sum(in_wall & outside) > 50
    r = s.rollout(tw, grad=True, segment=16, record=[1, T - 1])  # two segments, one cut through a step
    rng = np.random.default_rng(0)
    w = rng.normal(size=(s.n, 3)).astype(np.float32)
    wF = rng.normal(size=(s.n, 3, 3)).astype(np.float32)
    order = slice(None, None, -1) if reverse else slice(None)
    # a loss on every field, so that each of the reverses' outputs is differentiated
    g = s.backward(r, {T - 1: {"x": w[order], "F": wF[order], "C": 0.01 * wF[order]}, 1: {"v": w[order]}})
    out = {"twists": g.twists, **{f: g.initial_state[f][order] for f in "xvCF"},
           **{f"pose.{k}": v for k, v in g.initial_pose.items()},
           **{f"{m}.{k}": np.float64(v) for m, d in g.material.items() for k, v in d.items()}}
    return out


def _rel(a, b):
    return float(np.abs(np.asarray(a) - np.asarray(b)).max() / (np.abs(np.asarray(a)).max() or 1.0))


@pytest.mark.parametrize("material, knife, walls", [("jelly", True, False), ("dough", False, False),
                                                    ("play_sand", False, False), ("dough", False, True),
                                                    ("jelly", True, True)])
def test_hand_adjoints_match_warp_autodiff(material, knife, walls):
    warp = _gradients(material, "warp", knife=knife, walls=walls)
    hand = _gradients(material, "hand", knife=knife, walls=walls)
    noise = _gradients(material, "warp", reverse=True, knife=knife, walls=walls)
    assert np.abs(warp["twists"]).max() > 0 and np.abs(warp["x"]).max() > 0
    for key in warp:
        assert np.all(np.isfinite(hand[key])), key
        yardstick = max(2.0 * _rel(warp[key], noise[key]), 1e-5)
        assert _rel(warp[key], hand[key]) <= yardstick, (key, _rel(warp[key], hand[key]), yardstick)
    if material == "jelly":  # no SVD in the loop: float32 rounding alone
        assert max(_rel(warp[k], hand[k]) for k in ("twists", "x", "v", "C", "F")) < 1e-5


# ------------------------------------------------------------------ warp's adjoints of the functions
# The branchy functions whose adjoints stay warp's (the walls' and the contact's Coulomb friction, the
# von Mises return) against central differences of their own forward. warp 1.0.x drops the gradient
# through a branch that reassigns an alias (kernels.py, NO_ALIAS): this is where that shows first.
from psag.sim import kernels as K  # noqa: E402
from psag.sim.init import ensure_warp  # noqa: E402

ensure_warp()
import warp as wp  # noqa: E402


@wp.kernel
def _coulomb_k(v: wp.array(dtype=wp.vec3), n: wp.array(dtype=wp.vec3), out: wp.array(dtype=wp.vec3)):
    p = wp.tid()
    out[p] = K.coulomb(v[p], n[p], 0.5)


@wp.kernel
def _wall_k(v: wp.array(dtype=wp.vec3), n: wp.array(dtype=wp.vec3), out: wp.array(dtype=wp.vec3)):
    p = wp.tid()  # a node in the corner of the floor and the -x wall of a 20^3 grid (3 layers)
    out[p] = K.wall_velocity(v[p], 1, 10, 2, 20, 20, 20, 3, 0.5)


@wp.kernel
def _plastic_k(F: wp.array(dtype=wp.mat33), n: wp.array(dtype=wp.vec3), out: wp.array(dtype=wp.mat33)):
    p = wp.tid()
    out[p] = K.plastic_return(K.VON_MISES, F[p], 1.0, 1.0, 0.02, 0.0)


def _fd_check(kernel, x, n, dtype):
    """max |warp's adjoint - central differences| / max |adjoint| of <g, kernel(x)> at x."""
    rng = np.random.default_rng(1)
    out_np = np.zeros_like(x)
    g = rng.normal(size=x.shape).astype(np.float32)
    n_wp = wp.array(n, dtype=wp.vec3)

    def f(xx):
        out = wp.zeros(len(xx), dtype=dtype)
        wp.launch(kernel, dim=len(xx), inputs=[wp.array(xx.astype(np.float32), dtype=dtype), n_wp, out])
        return (out.numpy().astype(np.float64) * g).reshape(len(xx), -1).sum(1)

    xa = wp.array(x, dtype=dtype, requires_grad=True)
    out = wp.array(out_np, dtype=dtype, requires_grad=True)
    tape = wp.Tape()
    with tape:
        wp.launch(kernel, dim=len(x), inputs=[xa, n_wp, out])
    tape.backward(grads={out: wp.array(g, dtype=dtype)})
    ad = xa.grad.numpy().reshape(len(x), -1).astype(np.float64)
    fd = np.zeros_like(ad)
    h = 1e-3
    flat = x.reshape(len(x), -1)
    for c in range(flat.shape[1]):
        e = np.zeros_like(flat)
        e[:, c] = h
        fd[:, c] = (f((flat + e).reshape(x.shape)) - f((flat - e).reshape(x.shape))) / (2 * h)
    return float(np.abs(ad - fd).max() / np.abs(ad).max())


def test_warp_adjoints_of_the_branchy_functions():
    rng = np.random.default_rng(0)
    m = 256
    n = rng.normal(size=(m, 3))
    n = (n / np.linalg.norm(n, axis=1, keepdims=True)).astype(np.float32)
    v = rng.normal(size=(m, 3)).astype(np.float32)
    vn = (v * n).sum(1)
    vt = np.linalg.norm(v - vn[:, None] * n, axis=1)
    ok = (np.abs(vn) > 0.05) & (np.abs(1 + 0.5 * vn / vt) > 0.05)  # away from the kinks
    assert ok[vn < 0].sum() > 50  # the friction branch is taken
    assert _fd_check(_coulomb_k, v[ok], n[ok], wp.vec3) < 1e-3
    # the walls: approaching the floor and the -x wall, each with friction (away from the kinks)
    w = np.stack([rng.uniform(-1.0, -0.3, m), rng.normal(size=m), rng.uniform(-0.6, -0.2, m)], 1)
    w[:, 1] += np.sign(w[:, 1]) * 1.5
    assert _fd_check(_wall_k, w.astype(np.float32), n, wp.vec3) < 1e-3
    # the von Mises return of a strain well past yield (distinct singular values)
    F = np.eye(3) + 0.15 * rng.normal(size=(m, 3, 3))
    s = np.linalg.svd(F, compute_uv=False)
    keep = (np.diff(s, axis=1).min(1) < -0.05) & (s[:, 2] > 0.5)
    assert keep.sum() > 50
    assert _fd_check(_plastic_k, F[keep].astype(np.float32), n[keep], wp.mat33) < 1e-2
