"""The Eq. 1 terms' own gradients against central differences, and the simulator's restore."""
import numpy as np
import pytest

import psag.sim as sim
from psag.ground import losses as L

RNG = np.random.default_rng(0)


def _fd(f, x, h=1e-6):
    g = np.zeros_like(x)
    for i in np.ndindex(x.shape):
        e = np.zeros_like(x)
        e[i] = h
        g[i] = (f(x + e) - f(x - e)) / (2 * h)
    return g


def test_contact_kl_gradients():
    x = RNG.uniform(0, 0.05, (40, 3))
    pts = RNG.uniform(0, 0.05, (6, 3))
    phi0 = RNG.normal(0, 0.01, 40)
    J = RNG.normal(size=(40, 3))                 # phi depends on x linearly here: phi = phi0 + J . x

    def kl(xx):
        q, dw, ws = L.target_distribution(xx, pts, 0.01)
        return L.contact_kl(phi0 + np.sum(J * xx, 1), q, 0.005, dw, ws)[0]

    q, dw, ws = L.target_distribution(x, pts, 0.01)
    _, dphi, dq = L.contact_kl(phi0 + np.sum(J * x, 1), q, 0.005, dw, ws)
    np.testing.assert_allclose(dphi[:, None] * J + dq, _fd(kl, x), rtol=1e-4, atol=1e-6)


def test_kl_is_zero_where_the_distributions_agree():
    phi = np.linspace(-0.01, 0.02, 30)
    logw = -L.softplus(phi / 0.004)
    p = np.exp(logw - np.logaddexp.reduce(logw))
    kl, dphi, _ = L.contact_kl(phi, p, 0.004)
    assert abs(kl) < 1e-12 and np.abs(dphi).max() < 1e-12


def test_separation_gradient_and_zero_when_apart():
    x = np.concatenate([RNG.uniform([0, 0, 0], [0.02, 0.02, 0.02], (30, 3)),
                        RNG.uniform([0.021, 0, 0], [0.04, 0.02, 0.02], (30, 3))])
    side = L.cut_sides(x, np.array([0.03, 0.01, 0.01]), np.array([0.01, 0.01, 0.01]))
    cost, g = L.separation(x, side, 0.006)
    assert cost > 0
    np.testing.assert_allclose(g, _fd(lambda xx: L.separation(xx, side, 0.006)[0], x), rtol=1e-4, atol=1e-6)
    apart = x + np.where(side[:, None], [0.01, 0, 0], [0, 0, 0])
    assert L.separation(apart, side, 0.006)[0] == 0.0


def test_pose_gradient_of_twists_against_integration():
    """d(pose distance)/d twists against the exact integration of world twists (v, then omega)."""
    from scipy.spatial.transform import Rotation

    T, K = 0.1, 4
    tw = RNG.normal(0, 0.3, (K, 6))
    ref = np.tile(np.eye(4), (K, 1, 1))
    ref[:, :3, 3] = RNG.normal(0, 0.02, (K, 3))

    def poses(t):
        P, cur = [], np.eye(4)
        for k in range(K):
            cur = cur.copy()
            cur[:3, 3] += T * t[k, :3]
            cur[:3, :3] = Rotation.from_rotvec(T * t[k, 3:]).as_matrix() @ cur[:3, :3]
            P.append(cur)
        return np.stack(P)

    P = poses(tw)
    d, gp, gth = L.pose_distance(P, ref, 0.05)
    g = L.pose_grad_to_twists(gp, gth, P, T)
    fd = _fd(lambda t: L.pose_distance(poses(t), ref, 0.05)[0].sum(), tw)
    np.testing.assert_allclose(g[:, :3], fd[:, :3], rtol=1e-5, atol=1e-7)
    np.testing.assert_allclose(g[:, 3:], fd[:, 3:], rtol=0.1, atol=5e-3)   # first order in the rotations


def test_restore_replays_identically():
    cfg = sim.SimConfig(box_lo=(0, 0, 0), box_hi=(0.2, 0.2, 0.2), res=16, dt=5e-4, substeps=10)
    body = sim.ParticleBody.fill("b", sim.material("jelly"), [sim.Shape.box((0.02, 0.02, 0.02))], pos=(0.1, 0.1, 0.06),
                                 spacing=cfg.dx / 2)
    col = sim.Collider("p", [sim.Shape.box((0.01, 0.03, 0.03))], pos=(0.06, 0.1, 0.06))
    s = sim.Simulator(sim.Scene(cfg, [body], [col]))
    tw = np.zeros((3, 1, 6))
    tw[:, 0, 0] = 0.2
    s.rollout(tw[:1])
    snap = s.snapshot()
    a = s.rollout(tw)
    s.restore(snap)
    b = s.rollout(tw)
    np.testing.assert_array_equal(a.states[2].x, b.states[2].x)
    np.testing.assert_array_equal(a.poses, b.poses)


def test_end_snapshot_is_where_the_rollout_left_the_simulator():
    """Restoring a rollout's end snapshot (optimize.end_snapshot) and going on gives what going on
    straight after that rollout gives."""
    from psag.ground.optimize import end_snapshot

    cfg = sim.SimConfig(box_lo=(0, 0, 0), box_hi=(0.2, 0.2, 0.2), res=16, dt=5e-4, substeps=10)
    body = sim.ParticleBody.fill("b", sim.material("jelly"), [sim.Shape.box((0.02, 0.02, 0.02))], pos=(0.1, 0.1, 0.06),
                                 spacing=cfg.dx / 2)
    col = sim.Collider("p", [sim.Shape.box((0.01, 0.03, 0.03))], pos=(0.06, 0.1, 0.06))
    s = sim.Simulator(sim.Scene(cfg, [body], [col]))
    tw = np.zeros((3, 1, 6))
    tw[:, 0, 0] = 0.2
    tw[:, 0, 5] = 0.5
    snap = s.snapshot()
    r = s.rollout(tw[:2], grad=True, record=[0, 1])
    straight = s.rollout(tw[2:])
    s.restore(snap)
    s.rollout(-tw[:2])                        # elsewhere
    s.restore(end_snapshot(snap, r, cfg.step_duration))
    assert s.time == pytest.approx(2 * cfg.step_duration) and s.steps_done == 2
    again = s.rollout(tw[2:])
    np.testing.assert_array_equal(again.states[0].x, straight.states[0].x)
    np.testing.assert_array_equal(again.poses, straight.poses)
