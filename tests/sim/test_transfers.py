"""Free fall and the conservation properties of the P2G/G2P transfers."""
import numpy as np

import psag.sim as sim
from tests.sim.builders import block


def test_free_fall_matches_gt2_over_2(small_box):
    cfg = sim.SimConfig(**small_box, dt=2e-4, substeps=25)
    b = block("cube", sim.material("jelly"), (0.02, 0.02, 0.02), (0.1, 0.1, 0.15), cfg.dx)
    s = sim.Simulator(sim.Scene(cfg, [b]))
    z0 = s.state().x[:, 2].mean()
    steps = 8
    for _ in range(steps):
        s.step()
    t = steps * cfg.step_duration
    drop = z0 - s.state().x[:, 2].mean()
    assert abs(drop - 0.5 * 9.81 * t * t) < 0.01 * 0.5 * 9.81 * t * t
    # every particle falls together: no spurious deformation from the transfers
    assert np.std(s.state().v[:, 2]) < 1e-4 * 9.81 * t


def test_mass_and_momentum_conserved_without_external_force(small_box):
    cfg = sim.SimConfig(**small_box, dt=1e-4, substeps=10, gravity=(0.0, 0.0, 0.0))
    rng = np.random.default_rng(3)
    b = block("cube", sim.material("jelly"), (0.03, 0.03, 0.03), (0.1, 0.1, 0.1), cfg.dx)
    v = rng.normal(scale=0.05, size=b.points.shape).astype(np.float32)
    s = sim.Simulator(sim.Scene(cfg, [b]))
    s._initial["v"] = v
    s._states[0].load(s._initial)
    m = s.particle_mass[:, None]
    p0 = (m * v).sum(0)
    c0 = (m * b.points).sum(0) / m.sum()  # a fixed point near the block, so L is not dominated by p
    L0 = (m * np.cross(s.state().x - c0, v)).sum(0)
    for _ in range(5):
        s.step()
    st = s.state()
    # the grid of the last substep carries exactly the particles' mass
    assert abs(s._grid.m.numpy().sum() - m.sum()) < 1e-5 * m.sum()
    p1 = (m * st.v).sum(0)
    assert np.linalg.norm(p1 - p0) < 1e-4 * np.abs(m * v).sum()
    # APIC keeps angular momentum too, once the affine part of each particle is counted
    dx2 = cfg.dx ** 2 / 4.0
    spin = np.einsum("n,nij->nij", m[:, 0] * dx2, st.C)
    L1 = (m * np.cross(st.x - c0, st.v)).sum(0) + np.array(
        [(spin[:, 2, 1] - spin[:, 1, 2]).sum(), (spin[:, 0, 2] - spin[:, 2, 0]).sum(), (spin[:, 1, 0] - spin[:, 0, 1]).sum()])
    assert np.linalg.norm(L1 - L0) < 1e-2 * np.linalg.norm(L0)


def test_tool_pose_follows_its_twist(small_box):
    cfg = sim.SimConfig(**small_box, dt=2e-4, substeps=25)
    b = block("cube", sim.material("jelly"), (0.02, 0.02, 0.02), (0.1, 0.1, 0.06), cfg.dx)
    pin = sim.Collider("pin", [sim.Shape.cylinder(0.01, 0.04)], pos=(0.1, 0.05, 0.15), quat=(np.cos(np.pi / 4), np.sin(np.pi / 4), 0, 0))
    s = sim.Simulator(sim.Scene(cfg, [b], [pin]))
    w, v = 3.0, 0.05  # rad/s about z, m/s along x
    steps = 20
    for _ in range(steps):
        s.step([[v, 0, 0, 0, 0, w]])
    t = steps * cfg.step_duration
    pos, quat = s.tool_pose("pin")
    assert np.allclose(pos, [0.1 + v * t, 0.05, 0.15], atol=1e-6)
    # q(t) = rot_z(w t) * q0
    h = 0.5 * w * t
    qz = np.array([np.cos(h), 0, 0, np.sin(h)])
    q0 = np.array([np.cos(np.pi / 4), np.sin(np.pi / 4), 0, 0])
    ref = np.array([qz[0] * q0[0] - qz[3] * q0[3], qz[0] * q0[1] - qz[3] * q0[2],
                    qz[0] * q0[2] + qz[3] * q0[1], qz[0] * q0[3] + qz[3] * q0[0]])
    assert np.abs(quat - ref).max() < 2e-3
