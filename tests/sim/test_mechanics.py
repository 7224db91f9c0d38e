"""Mechanics against analytic expectations: elasticity, contact force, liquid, plasticity, sand."""
import numpy as np
import pytest

import psag.sim as sim
from psag.sim import observables as obs
from tests.sim.builders import block, top_height


def test_elastic_column_under_its_own_weight_shortens_as_E_predicts(small_box):
    # uniaxial stress sigma(z) = rho g (H - z) with nu = 0: u(z) = rho g / E (H z - z^2 / 2)
    cfg = sim.SimConfig(**small_box, dt=4e-4, substeps=25, damping=30.0, wall_friction=0.0)
    E, rho, H = 1.5e4, 1000.0, 0.12
    mat = sim.Material("column", "elastic", density=rho, E=E, nu=0.0)
    floor = cfg.box_lo[2] + cfg.bound * cfg.dx
    b = block("column", mat, (0.02, 0.02, H / 2), (0.1, 0.1, floor + H / 2), cfg.dx)
    s = sim.Simulator(sim.Scene(cfg, [b]))
    z_rel = b.points[:, 2] - floor
    lower = (z_rel > 0.2 * H) & (z_rel < 0.3 * H)
    upper = (z_rel > 0.7 * H) & (z_rel < 0.8 * H)
    gap0 = b.points[upper, 2].mean() - b.points[lower, 2].mean()
    for _ in range(40):
        s.step()
    x = s.state().x
    shortening = gap0 - (x[upper, 2].mean() - x[lower, 2].mean())
    u = lambda z: rho * 9.81 / E * (H * z - z * z / 2)
    expected = u(z_rel[upper].mean()) - u(z_rel[lower].mean())
    assert abs(shortening - expected) < 0.10 * expected, (shortening, expected)


def test_block_resting_on_a_still_plate_loads_it_with_its_weight(small_box):
    cfg = sim.SimConfig(**small_box, dt=2e-4, substeps=25, damping=20.0)
    b = block("block", sim.material("jelly"), (0.02, 0.02, 0.02), (0.1, 0.1, 0.105), cfg.dx)
    # the plate's origin sits 3 cm to -x of the block, so the weight also twists it about +y
    plate = sim.Collider("plate", [sim.Shape.box((0.06, 0.05, 0.01), pos=(0.03, 0.0, 0.0))], pos=(0.07, 0.1, 0.07),
                         friction=0.5)
    s = sim.Simulator(sim.Scene(cfg, [b], [plate]))
    wrench = np.array([s.step(np.zeros((1, 6))).wrench[0] for _ in range(90)])[-20:].mean(0)
    weight = b.mass * 9.81
    # the material pushes the plate down (-z) with its weight once it has settled
    assert abs(-wrench[2] - weight) < 0.05 * weight, (wrench, weight)
    assert np.abs(wrench[:2]).max() < 0.02 * weight
    # torque about the plate origin: r x F with r = (0.03, 0, h) and F = (0, 0, -W)
    assert abs(wrench[4] - 0.03 * weight) < 0.05 * 0.03 * weight, (wrench, weight)


def test_liquid_at_rest_in_a_cup_keeps_its_volume_and_stays_in(small_box):
    cfg = sim.SimConfig(**small_box, dt=2e-4, substeps=25)
    floor = cfg.box_lo[2] + cfg.bound * cfg.dx
    # walls two cells thick: the grid resolves what is inside the wall and what is not
    cup = sim.Collider("cup", [sim.Shape.cup(0.055, 0.045, 0.02)], pos=(0.1, 0.1, floor + 0.045), kinematic=False,
                       cavity=sim.Shape.cylinder(0.035, 0.045, pos=(0.0, 0.0, 0.02)))
    water = sim.ParticleBody.fill("water", sim.material("water"), [sim.Shape.cylinder(0.03, 0.025)],
                                  pos=(0.1, 0.1, floor + 0.056), spacing=cfg.dx / 2)
    s = sim.Simulator(sim.Scene(cfg, [water], [cup]))
    volume0 = water.particle_volume * len(water.points)
    for _ in range(60):
        s.step()
    st = s.state()
    J = np.linalg.det(st.F)
    volume = float((water.particle_volume * J).sum())
    assert abs(volume - volume0) < 0.02 * volume0
    assert obs.fraction_inside(s, "cup", "water") > 0.995
    assert np.abs(st.v).max() < 0.2  # at rest, up to the pressure waves of settling


def test_knife_pushed_through_dough_leaves_two_pieces(small_box):
    cfg = sim.SimConfig(**small_box, dt=2e-4, substeps=25)
    floor = cfg.box_lo[2] + cfg.bound * cfg.dx
    dough = block("dough", sim.material("dough"), (0.04, 0.02, 0.015), (0.1, 0.1, floor + 0.015), cfg.dx)
    # a blade one cell thick with a 90-degree edge below it
    c, s8 = np.cos(np.pi / 8), np.sin(np.pi / 8)
    knife = sim.Collider("knife", [sim.Shape.box((0.005, 0.04, 0.03)),
                                   sim.Shape.box((0.0035, 0.04, 0.0035), pos=(0, 0, -0.03), quat=(c, 0, s8, 0))],
                         pos=(0.1, 0.1, floor + 0.068), friction=0.2, stick=False)
    s = sim.Simulator(sim.Scene(cfg, [dough], [knife]))
    _, n_before = obs.components(s.state(), "dough", radius=0.75 * cfg.dx)
    assert n_before == 1
    down = np.array([[0.0, 0.0, -0.2, 0.0, 0.0, 0.0]])
    peak = 0.0
    for _ in range(int(0.07 / (0.2 * cfg.step_duration))):
        peak = max(peak, s.step(down).wrench[0, 2])
    labels, n = obs.components(s.state(), "dough", radius=0.75 * cfg.dx)
    assert n == 2
    x = s.state().x[s.state().of("dough")]
    # one piece on each side of the blade, and the dough resisted the cut (pushes the knife up)
    assert set(np.sign(x[labels == 0, 0] - 0.1)) != set(np.sign(x[labels == 1, 0] - 0.1))
    assert peak > 0.0
    # nothing of the dough is left inside the blade
    assert obs.signed_distance(s, "knife", x).min() > -0.25 * cfg.dx


def _press_and_release(small_box, yield_stress):
    cfg = sim.SimConfig(**small_box, dt=2e-4, substeps=25, damping=20.0)
    floor = cfg.box_lo[2] + cfg.bound * cfg.dx
    mat = sim.Material("clay", "von_mises", density=1200.0, E=3e4, nu=0.3, yield_stress=yield_stress)
    b = block("clay", mat, (0.03, 0.03, 0.02), (0.1, 0.1, floor + 0.02), cfg.dx)
    h0 = floor + 0.04
    plate = sim.Collider("plate", [sim.Shape.box((0.06, 0.06, 0.02))], pos=(0.1, 0.1, h0 + 0.02 + 0.002), friction=0.0)
    s = sim.Simulator(sim.Scene(cfg, [b], [plate]))
    for _ in range(10):
        s.step(np.zeros(6))
    before = top_height(s.state(), "clay")
    speed = 0.05
    n_press = int(0.012 / (speed * cfg.step_duration))  # 12 mm of 40: 30 % nominal strain
    for _ in range(n_press):
        s.step([0, 0, -speed, 0, 0, 0])
    for _ in range(n_press):
        s.step([0, 0, speed, 0, 0, 0])
    s.step([0, 0, 0.5, 0, 0, 0])  # clear the plate away
    for _ in range(40):
        s.step(np.zeros(6))
    return before - floor, top_height(s.state(), "clay") - floor


def test_von_mises_block_keeps_a_permanent_set_past_yield(small_box):
    before, after = _press_and_release(small_box, yield_stress=300.0)
    assert after < 0.85 * before


def test_von_mises_block_springs_back_below_yield(small_box):
    before, after = _press_and_release(small_box, yield_stress=1e6)
    assert abs(after - before) < 0.05 * before


def _cone(angle_deg, spacing, base=(0.1, 0.1, 0.03), radius=0.06):
    ax = np.arange(-radius, radius, spacing) + spacing / 2
    az = np.arange(0.0, radius, spacing) + spacing / 2
    g = np.stack(np.meshgrid(ax, ax, az, indexing="ij"), -1).reshape(-1, 3)
    keep = g[:, 2] < (radius - np.hypot(g[:, 0], g[:, 1])) * np.tan(np.radians(angle_deg))
    return g[keep] + np.asarray(base)


def _flank_angle(x, center=(0.1, 0.1), floor=0.03):
    """Slope of a pile's flank: top-surface height against radius, between toe and crest."""
    r = np.hypot(x[:, 0] - center[0], x[:, 1] - center[1])
    h = x[:, 2] - floor
    edges = np.linspace(0.0, np.quantile(r, 0.98), 12)
    rc, hc = [], []
    for a, c in zip(edges[:-1], edges[1:]):
        sel = (r >= a) & (r < c)
        if sel.sum() > 5:
            rc.append(0.5 * (a + c))
            hc.append(np.quantile(h[sel], 0.9))
    rc, hc = np.array(rc), np.array(hc)
    flank = (hc < 0.8 * hc.max()) & (hc > 0.15 * hc.max())
    return float(np.degrees(np.arctan(-np.polyfit(rc[flank], hc[flank], 1)[0])))


def _settle(box, points, friction_angle, steps=60):
    cfg = sim.SimConfig(**box, dt=2e-4, substeps=25, wall_friction=0.8)
    sand = sim.material("play_sand", friction_angle=friction_angle)
    s = sim.Simulator(sim.Scene(cfg, [sim.ParticleBody("sand", sand, points, particle_volume=(cfg.dx / 2) ** 3)]))
    for _ in range(steps):
        s.step()
    assert np.abs(s.state().v).max() < 0.05  # at rest
    return s.state().x


def test_sand_pile_stands_below_its_friction_angle_and_slumps_above(small_box):
    pile = _cone(28.0, small_box["box_hi"][0] / small_box["res"] / 2)
    start = _flank_angle(pile)
    # a flank flatter than the friction angle stands ...
    stands = _flank_angle(_settle(small_box, pile, friction_angle=35.0))
    assert abs(stands - start) < 3.0, (start, stands)
    # ... and one steeper than it slumps; at these 1 cm cells the pile's few cells (a free-surface
    # layer a cell or two deep carries no stress) let it over-run far below the friction angle,
    # so only the direction is asserted here; test_sand_pile_settles_near_its_friction_angle
    # checks the angle on a grid three times finer
    slumps = _flank_angle(_settle(small_box, pile, friction_angle=12.0))
    assert slumps < start - 6.0, (start, slumps)


@pytest.mark.slow
@pytest.mark.parametrize("friction_angle", [30.0, 35.0])
def test_sand_pile_settles_near_its_friction_angle(friction_angle):
    # a 45 degree cone slumps to its angle of repose; on 3.3 mm cells (15 across the pile's radius)
    # it ends within 10 % of the friction angle for sand-like angles (30-35 degrees: 27.0 and 37.4
    # measured). Flatter materials over-run more (25 -> 18, 20 -> 12 degrees): the slump's momentum
    # carries them past repose, which a rate-independent Drucker-Prager model does not damp.
    L, res = 0.14, 42
    box = dict(box_lo=(0.0, 0.0, 0.0), box_hi=(L, L, 0.6 * L), res=res)
    dx = L / res
    center, floor = (L / 2, L / 2), 3 * dx
    pile = _cone(45.0, dx / 2, base=(center[0], center[1], floor), radius=0.05)
    assert _flank_angle(pile, center, floor) > friction_angle + 5.0
    settled = _flank_angle(_settle(box, pile, friction_angle), center, floor)
    assert abs(settled - friction_angle) < 0.15 * friction_angle, settled
