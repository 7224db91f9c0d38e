"""Warp kernels of the explicit MLS-MPM (APIC transfers, quadratic B-splines).

One code path for CPU and CUDA, float32, written against the warp API that 1.0.2 and 1.19 share
(output-argument ``svd3``, explicit ``atomic_add``, ``wp.constant`` globals).
Conventions: twists are ``spatial_vector(v, w)`` (linear velocity of the collider origin first,
then angular velocity, both world frame); warp quaternions are (x, y, z, w).
No ``from __future__ import annotations`` here: warp 1.0.2 reads the kernels' type hints as objects.
"""
import numpy as np
import warp as wp

ELASTIC = wp.constant(0)
VON_MISES = wp.constant(1)
DRUCKER_PRAGER = wp.constant(2)
FLUID = wp.constant(3)
MODEL_IDS = {"elastic": 0, "von_mises": 1, "drucker_prager": 2, "fluid": 3}

BOX = wp.constant(0)
SPHERE = wp.constant(1)
CYLINDER = wp.constant(2)
CAPSULE = wp.constant(3)
CUP = wp.constant(4)
TRAY = wp.constant(5)
MESH = wp.constant(6)
SHAPE_IDS = {"box": 0, "sphere": 1, "cylinder": 2, "capsule": 3, "cup": 4, "tray": 5, "mesh": 6}  # the ids above

MIN_STRETCH = wp.constant(0.05)

# NO_ALIAS: in a function that warp differentiates, a variable that starts as another one (``out = v``)
# and is reassigned in a branch starts as a copy (``out = v * 1.0``, exact). warp 1.0.x (the GPU
# machine's) generates a wrong adjoint for the alias: the gradient through the branch is dropped
# (NVIDIA/warp#202, fixed in later releases; tests/sim/test_adjoints.py checks these functions).


@wp.func
def zero33() -> wp.mat33:
    return wp.mat33(0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)


@wp.func
def eye33() -> wp.mat33:
    return wp.mat33(1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0)


# ----------------------------------------------------------------------------------- distances
@wp.func
def sdf_box(p: wp.vec3, h: wp.vec3) -> float:
    qx = wp.abs(p[0]) - h[0]
    qy = wp.abs(p[1]) - h[1]
    qz = wp.abs(p[2]) - h[2]
    outside = wp.length(wp.vec3(wp.max(qx, 0.0), wp.max(qy, 0.0), wp.max(qz, 0.0)))
    return outside + wp.min(wp.max(qx, wp.max(qy, qz)), 0.0)


@wp.func
def sdf_cylinder(p: wp.vec3, r: float, hh: float) -> float:
    dr = wp.length(wp.vec2(p[0], p[1])) - r
    dz = wp.abs(p[2]) - hh
    return wp.min(wp.max(dr, dz), 0.0) + wp.length(wp.vec2(wp.max(dr, 0.0), wp.max(dz, 0.0)))


@wp.func
def sdf_capsule(p: wp.vec3, r: float, hh: float) -> float:
    z = wp.clamp(p[2], -hh, hh)
    return wp.length(p - wp.vec3(0.0, 0.0, z)) - r


@wp.func
def sdf_volume(p: wp.vec3, vol: wp.array3d(dtype=float), vlo: wp.vec3, vinv: float) -> float:
    q = (p - vlo) * vinv
    nx = float(vol.shape[0] - 1) - 0.001
    ny = float(vol.shape[1] - 1) - 0.001
    nz = float(vol.shape[2] - 1) - 0.001
    qc = wp.vec3(wp.clamp(q[0], 0.0, nx), wp.clamp(q[1], 0.0, ny), wp.clamp(q[2], 0.0, nz))
    i = int(qc[0])
    j = int(qc[1])
    k = int(qc[2])
    tx = qc[0] - float(i)
    ty = qc[1] - float(j)
    tz = qc[2] - float(k)
    c00 = vol[i, j, k] * (1.0 - tx) + vol[i + 1, j, k] * tx
    c10 = vol[i, j + 1, k] * (1.0 - tx) + vol[i + 1, j + 1, k] * tx
    c01 = vol[i, j, k + 1] * (1.0 - tx) + vol[i + 1, j, k + 1] * tx
    c11 = vol[i, j + 1, k + 1] * (1.0 - tx) + vol[i + 1, j + 1, k + 1] * tx
    c0 = c00 * (1.0 - ty) + c10 * ty
    c1 = c01 * (1.0 - ty) + c11 * ty
    # outside the sampled box: the boundary value plus the distance to the box
    return c0 * (1.0 - tz) + c1 * tz + wp.length(q - qc) / vinv


@wp.func
def shape_sdf(kind: int, p: wp.vec3, a: wp.vec4, vol: wp.array3d(dtype=float), vlo: wp.vec3, vinv: float) -> float:
    d = float(0.0)
    if kind == BOX:
        d = sdf_box(p, wp.vec3(a[0], a[1], a[2]))
    if kind == SPHERE:
        d = wp.length(p) - a[0]
    if kind == CYLINDER:
        d = sdf_cylinder(p, a[0], a[1])
    if kind == CAPSULE:
        d = sdf_capsule(p, a[0], a[1])
    if kind == CUP:
        outer = sdf_cylinder(p, a[0], a[1])
        inner = sdf_cylinder(p - wp.vec3(0.0, 0.0, a[2]), a[0] - a[2], a[1])
        d = wp.max(outer, -inner)
    if kind == TRAY:
        outer = sdf_box(p, wp.vec3(a[0], a[1], a[2]))
        inner = sdf_box(p - wp.vec3(0.0, 0.0, a[3]), wp.vec3(a[0] - a[3], a[1] - a[3], a[2]))
        d = wp.max(outer, -inner)
    if kind == MESH:
        d = sdf_volume(p, vol, vlo, vinv)
    return d


@wp.func
def shape_normal(kind: int, p: wp.vec3, a: wp.vec4, vol: wp.array3d(dtype=float), vlo: wp.vec3, vinv: float,
                 h: float) -> wp.vec3:
    ex = wp.vec3(h, 0.0, 0.0)
    ey = wp.vec3(0.0, h, 0.0)
    ez = wp.vec3(0.0, 0.0, h)
    g = wp.vec3(
        shape_sdf(kind, p + ex, a, vol, vlo, vinv) - shape_sdf(kind, p - ex, a, vol, vlo, vinv),
        shape_sdf(kind, p + ey, a, vol, vlo, vinv) - shape_sdf(kind, p - ey, a, vol, vlo, vinv),
        shape_sdf(kind, p + ez, a, vol, vlo, vinv) - shape_sdf(kind, p - ez, a, vol, vlo, vinv),
    )
    return g / (wp.length(g) + 1.0e-12)


@wp.func
def coulomb(vrel: wp.vec3, n: wp.vec3, mu: float) -> wp.vec3:
    """Remove the approaching normal velocity; Coulomb friction on the tangential part."""
    vn = wp.dot(vrel, n)
    out = vrel * 1.0  # a copy, not an alias: see NO_ALIAS above
    if vn < 0.0:
        vt = vrel - vn * n
        vt_len = wp.length(vt)
        scale = wp.max(0.0, 1.0 + mu * vn / (vt_len + 1.0e-12))
        out = vt * scale
    return out


# ------------------------------------------------------------------------------ constitutive
@wp.func
def hencky(s: wp.vec3) -> wp.vec3:
    """Principal Hencky (log) strains from singular values, clamped against collapse."""
    return wp.vec3(wp.log(wp.max(s[0], MIN_STRETCH)), wp.log(wp.max(s[1], MIN_STRETCH)),
                   wp.log(wp.max(s[2], MIN_STRETCH)))


@wp.func
def kirchhoff(model: int, F: wp.mat33, C: wp.mat33, mu: float, lam: float, visc: float) -> wp.mat33:
    tau = zero33()
    if model == FLUID:
        J = wp.determinant(F)
        tau = (lam * (J - 1.0) * J) * eye33() + (visc * J) * (C + wp.transpose(C))
    if model == DRUCKER_PRAGER:
        U = wp.mat33()
        s = wp.vec3()
        V = wp.mat33()
        wp.svd3(F, U, s, V)
        e = hencky(s)
        tr = e[0] + e[1] + e[2]
        d = 2.0 * mu * e + wp.vec3(lam * tr, lam * tr, lam * tr)
        tau = U * wp.diag(d) * wp.transpose(U)
    if model == ELASTIC or model == VON_MISES:
        J = wp.max(wp.determinant(F), 1.0e-4)
        tau = mu * (F * wp.transpose(F) - eye33()) + (lam * wp.log(J)) * eye33()
    return tau


@wp.func
def plastic_return(model: int, Ft: wp.mat33, mu: float, lam: float, ys: float, alpha: float) -> wp.mat33:
    Fn = Ft * 1.0  # a copy, not an alias: see NO_ALIAS above
    project = model == DRUCKER_PRAGER
    if model == VON_MISES:
        # the SVD costs most of a substep: skip it where the strain is surely below yield, judged
        # by dev(b - I) / 2 (the Hencky strain to first order) with a factor-2 margin, small strains only
        B = Ft * wp.transpose(Ft) - eye33()
        trB = (B[0, 0] + B[1, 1] + B[2, 2]) / 3.0
        D = B - trB * eye33()
        # (squared, with no sqrt: its adjoint at zero strain would turn the zero gradient into NaN)
        lim = 0.25 * ys / mu
        if 0.25 * wp.ddot(D, D) > lim * lim or wp.ddot(B, B) > 0.09:
            project = True
    if project:
        U = wp.mat33()
        s = wp.vec3()
        V = wp.mat33()
        wp.svd3(Ft, U, s, V)
        e = hencky(s)
        tr = e[0] + e[1] + e[2]
        eh = e - wp.vec3(tr / 3.0, tr / 3.0, tr / 3.0)
        en = wp.length(eh)
        if model == VON_MISES:
            dg = en - ys / (2.0 * mu)
            if dg > 0.0:
                e = e - (dg / en) * eh
                Fn = U * wp.diag(wp.vec3(wp.exp(e[0]), wp.exp(e[1]), wp.exp(e[2]))) * wp.transpose(V)
        if model == DRUCKER_PRAGER:
            if tr >= 0.0:
                Fn = U * wp.transpose(V)  # no tension: the grain separates
            else:
                dg = en + (3.0 * lam + 2.0 * mu) / (2.0 * mu) * tr * alpha
                if dg > 0.0:
                    e = e - (dg / (en + 1.0e-12)) * eh
                    Fn = U * wp.diag(wp.vec3(wp.exp(e[0]), wp.exp(e[1]), wp.exp(e[2]))) * wp.transpose(V)
    if model == FLUID:
        J = wp.clamp(wp.determinant(Ft), 0.5, 1.5)
        c = wp.pow(J, 1.0 / 3.0)
        Fn = wp.mat33(c, 0.0, 0.0, 0.0, c, 0.0, 0.0, 0.0, c)
    return Fn


# ------------------------------------------------------------------------------- transfers
@wp.func
def bspline(fx: wp.vec3) -> wp.mat33:
    """Rows: quadratic B-spline weights of the 3 nodes, columns: axes."""
    w0 = wp.vec3(0.5 * (1.5 - fx[0]) * (1.5 - fx[0]), 0.5 * (1.5 - fx[1]) * (1.5 - fx[1]),
                 0.5 * (1.5 - fx[2]) * (1.5 - fx[2]))
    w1 = wp.vec3(0.75 - (fx[0] - 1.0) * (fx[0] - 1.0), 0.75 - (fx[1] - 1.0) * (fx[1] - 1.0),
                 0.75 - (fx[2] - 1.0) * (fx[2] - 1.0))
    w2 = wp.vec3(0.5 * (fx[0] - 0.5) * (fx[0] - 0.5), 0.5 * (fx[1] - 0.5) * (fx[1] - 0.5),
                 0.5 * (fx[2] - 0.5) * (fx[2] - 0.5))
    return wp.mat33(w0[0], w0[1], w0[2], w1[0], w1[1], w1[2], w2[0], w2[1], w2[2])


@wp.func
def bspline_grad(fx: wp.vec3) -> wp.mat33:
    """d bspline(fx) / d fx, laid out as bspline's (each weight depends on its own axis only)."""
    return wp.mat33(fx[0] - 1.5, fx[1] - 1.5, fx[2] - 1.5,
                    -2.0 * (fx[0] - 1.0), -2.0 * (fx[1] - 1.0), -2.0 * (fx[2] - 1.0),
                    fx[0] - 0.5, fx[1] - 0.5, fx[2] - 0.5)


@wp.func
def base_node(xg: wp.vec3, nx: int, ny: int, nz: int) -> wp.vec3i:
    return wp.vec3i(wp.clamp(int(xg[0] - 0.5), 0, nx - 3), wp.clamp(int(xg[1] - 0.5), 0, ny - 3),
                    wp.clamp(int(xg[2] - 0.5), 0, nz - 3))


@wp.func
def node_velocity(mv: wp.vec3, m: float, gravity: wp.vec3, dt: float, damp: float) -> wp.vec3:
    """A node's velocity from its momentum and mass, gravity and damping applied."""
    v = wp.vec3(0.0, 0.0, 0.0)
    if m > 1.0e-15:
        v = (mv / m + dt * gravity) * damp
    return v


@wp.func
def wall_velocity(v: wp.vec3, i: int, j: int, k: int, nx: int, ny: int, nz: int, bound: int, mu: float) -> wp.vec3:
    """Coulomb walls on the ``bound`` outermost node layers of the box."""
    if i < bound:
        v = coulomb(v, wp.vec3(1.0, 0.0, 0.0), mu)
    if i >= nx - bound:
        v = coulomb(v, wp.vec3(-1.0, 0.0, 0.0), mu)
    if j < bound:
        v = coulomb(v, wp.vec3(0.0, 1.0, 0.0), mu)
    if j >= ny - bound:
        v = coulomb(v, wp.vec3(0.0, -1.0, 0.0), mu)
    if k < bound:
        v = coulomb(v, wp.vec3(0.0, 0.0, 1.0), mu)
    if k >= nz - bound:
        v = coulomb(v, wp.vec3(0.0, 0.0, -1.0), mu)
    return v


@wp.kernel
def grid_update(grid_mv: wp.array3d(dtype=wp.vec3), grid_m: wp.array3d(dtype=float), gravity: wp.vec3,
                dt: float, damp: float, bound: int, wall_mu: float, v_out: wp.array3d(dtype=wp.vec3)):
    """The grid pass of a scene without colliders (with colliders, ``collide`` does it)."""
    i, j, k = wp.tid()
    v = node_velocity(grid_mv[i, j, k], grid_m[i, j, k], gravity, dt, damp)
    v_out[i, j, k] = wall_velocity(v, i, j, k, v_out.shape[0], v_out.shape[1], v_out.shape[2], bound, wall_mu)


@wp.func
def pass_input(i: int, j: int, k: int, m: float, first: int, grid_mv: wp.array3d(dtype=wp.vec3),
               v_in: wp.array3d(dtype=wp.vec3), gravity: wp.vec3, dt: float, damp: float) -> wp.vec3:
    """A collider pass's incoming node velocity: the first pass makes it from the momentum (one
    grid pass fewer), later ones read the previous pass's."""
    v = wp.vec3(0.0, 0.0, 0.0)
    if first != 0:
        v = node_velocity(grid_mv[i, j, k], m, gravity, dt, damp)
    else:
        v = v_in[i, j, k]
    return v


@wp.func
def in_box(i: int, j: int, k: int, boxes: wp.array3d(dtype=int), step: int, sk: int) -> bool:
    return (i >= boxes[step, sk, 0] and i <= boxes[step, sk, 3] and j >= boxes[step, sk, 1]
            and j <= boxes[step, sk, 4] and k >= boxes[step, sk, 2] and k <= boxes[step, sk, 5])


@wp.func
def contact_velocity(v: wp.vec3, m: float, m_fric: float, xw: wp.vec3, X: wp.transform, tw: wp.spatial_vector,
                     shape_xf: wp.transform, kind: int, a: wp.vec4, vol: wp.array3d(dtype=float), vlo: wp.vec3,
                     vinv: float, dx: float, friction: float, softness: float, stick_depth: float, c: int,
                     impulse: wp.array(dtype=wp.vec3), ang_impulse: wp.array(dtype=wp.vec3),
                     work: wp.array(dtype=float)) -> wp.vec3:
    """A node's velocity after one collider shape (pose X, twist tw) acted on it, the node at xw
    with mass m and friction mass m_fric; the reaction and the work go to the accumulators."""
    Xs = wp.transform_multiply(X, shape_xf)
    pl = wp.transform_point(wp.transform_inverse(Xs), xw)
    phi = shape_sdf(kind, pl, a, vol, vlo, vinv)
    # full projection inside, fading as a half-Gaussian over a thin layer outside: its zero
    # slope at the surface makes the response (and so the loss) C1 in the collider pose
    influence = float(0.0)
    if phi <= 0.0:
        influence = 1.0
    elif softness > 0.0:
        if phi < 4.0 * softness:
            influence = wp.exp(-(phi / softness) * (phi / softness))
    out = v * 1.0  # a copy, not an alias: see NO_ALIAS above
    if influence > 0.0:
        nl = shape_normal(kind, pl, a, vol, vlo, vinv, 0.05 * dx)
        n = wp.transform_vector(Xs, nl)
        r = xw - wp.transform_get_translation(X)
        vc = wp.spatial_top(tw) + wp.cross(wp.spatial_bottom(tw), r)
        # (no square root of zero: a frictionless material's zero friction mass would get sqrt's
        # infinite slope, and its adjoint inf * 0 = NaN; mu stays 0 near there, so its gradient is 0)
        mu2 = friction * m_fric / m
        mu = float(0.0)
        if mu2 > 0.0:
            mu = wp.sqrt(mu2)
        vrel = coulomb(v - vc, n, mu)
        # deep inside the solid the nearest face is no guide (thin walls, concave corners):
        # such nodes move with the collider, so material cannot creep through it
        # (ramped in over one more stick_depth, so the response stays continuous in the pose)
        if stick_depth > 0.0:
            vrel = vrel * (1.0 - wp.clamp((-phi - stick_depth) / stick_depth, 0.0, 1.0))
        vnew = v + influence * (vc + vrel - v)
        dp = m * (vnew - v)
        # reaction on the collider, and the work its contact does on the material
        wp.atomic_add(impulse, c, -dp)
        wp.atomic_add(ang_impulse, c, -wp.cross(r, dp))
        wp.atomic_add(work, c, wp.dot(dp, vc))
        out = vnew
    return out


@wp.kernel
def collide(grid_m: wp.array3d(dtype=float), grid_mu: wp.array3d(dtype=float),
            v_in: wp.array3d(dtype=wp.vec3), v_out: wp.array3d(dtype=wp.vec3),
            first: int, grid_mv: wp.array3d(dtype=wp.vec3), gravity: wp.vec3, dt: float, damp: float,
            last: int, bound: int, wall_mu: float,
            lo: wp.vec3, dx: float, poses: wp.array2d(dtype=wp.transform),
            twists: wp.array2d(dtype=wp.spatial_vector), rows: wp.array2d(dtype=int), ri: int, c: int,
            shape_xf: wp.transform, kind: int, a: wp.vec4, vol: wp.array3d(dtype=float), vlo: wp.vec3,
            vinv: float, friction: float, softness: float, stick_depth: float, boxes: wp.array3d(dtype=int), sk: int,
            impulse: wp.array(dtype=wp.vec3), ang_impulse: wp.array(dtype=wp.vec3), work: wp.array(dtype=float)):
    """One collider shape's pass over the grid. ``rows[ri]``: (pose row, twist row) of this
    substep; ``boxes[twist row, sk]``: the (lo, hi) node indices shape ``sk`` can reach during that
    action step. The first shape's pass also makes the node velocities from the momenta (instead
    of reading ``v_in``), the last one applies the walls: one pass over the grid fewer each.
    Under the tape, ``collide_free`` and ``collide_contact`` do the same in two launches."""
    i, j, k = wp.tid()
    m = grid_m[i, j, k]
    v = pass_input(i, j, k, m, first, grid_mv, v_in, gravity, dt, damp)
    step = rows[ri, 1]
    # only nodes in the box the shape can reach during this action step need its distance
    if m > 1.0e-15 and in_box(i, j, k, boxes, step, sk):
        xw = lo + wp.vec3(float(i), float(j), float(k)) * dx
        v = contact_velocity(v, m, grid_mu[i, j, k], xw, poses[rows[ri, 0], c], twists[step, c], shape_xf, kind, a,
                             vol, vlo, vinv, dx, friction, softness, stick_depth, c, impulse, ang_impulse, work)
    if last != 0:
        v = wall_velocity(v, i, j, k, v_out.shape[0], v_out.shape[1], v_out.shape[2], bound, wall_mu)
    v_out[i, j, k] = v


@wp.kernel
def particle_nodes(x: wp.array(dtype=wp.vec3), lo: wp.vec3, inv_dx: float, nx: int, ny: int, nz: int,
                   rows: wp.array2d(dtype=int), ri: int, bounds: wp.array2d(dtype=int)):
    """bounds[the substep's pose row]: lo (i, j, k), hi (i, j, k) of the nodes the particles'
    B-splines reach (min / max by atomics over rows that start at (nx, ny, nz, -1, -1, -1))."""
    p = wp.tid()
    b = base_node((x[p] - lo) * inv_dx, nx, ny, nz)
    r = rows[ri, 0]
    for a in range(3):
        wp.atomic_min(bounds, r, a, b[a])
        wp.atomic_max(bounds, r, a + 3, b[a] + 2)


# nodes the free pass of the backward also visits on each side of the particles' node range: on
# CUDA the re-simulation's atomics may round the positions otherwise than the rollout's did
BOUNDS_MARGIN = wp.constant(1)


@wp.func
def bounds_node(a0: int, a1: int, a2: int, bounds: wp.array2d(dtype=int), r: int) -> wp.vec3i:
    """Thread (a0, a1, a2) of a launch over the particles' node range of pose row r (with margin)."""
    return wp.vec3i(wp.max(bounds[r, 0] - BOUNDS_MARGIN, 0) + a0, wp.max(bounds[r, 1] - BOUNDS_MARGIN, 0) + a1,
                    wp.max(bounds[r, 2] - BOUNDS_MARGIN, 0) + a2)


@wp.func
def in_bounds(n: wp.vec3i, bounds: wp.array2d(dtype=int), r: int, nx: int, ny: int, nz: int) -> bool:
    return (n[0] <= wp.min(bounds[r, 3] + BOUNDS_MARGIN, nx - 1) and n[1] <= wp.min(bounds[r, 4] + BOUNDS_MARGIN, ny - 1)
            and n[2] <= wp.min(bounds[r, 5] + BOUNDS_MARGIN, nz - 1))


@wp.kernel
def collide_free(grid_m: wp.array3d(dtype=float), v_in: wp.array3d(dtype=wp.vec3), v_out: wp.array3d(dtype=wp.vec3),
                 first: int, grid_mv: wp.array3d(dtype=wp.vec3), gravity: wp.vec3, dt: float, damp: float,
                 last: int, bound: int, wall_mu: float, rows: wp.array2d(dtype=int), ri: int,
                 boxes: wp.array3d(dtype=int), sk: int, bounds: wp.array2d(dtype=int)):
    """``collide`` at the nodes the particles reach (``bounds``, from the rollout: launched over the
    largest such range) outside shape ``sk``'s reach box. With ``collide_contact`` over the box, its
    form under the tape: the adjoint of the contact (warp's, dozens of adjoint variables per node)
    runs over the box only, the rest (adjoints.collide_free_adjoint) over the particles' nodes only.
    Nodes outside both keep what they held: no particle reads them in this substep."""
    a0, a1, a2 = wp.tid()
    n = bounds_node(a0, a1, a2, bounds, rows[ri, 0])
    i = n[0]
    j = n[1]
    k = n[2]
    if in_bounds(n, bounds, rows[ri, 0], v_out.shape[0], v_out.shape[1], v_out.shape[2]) and not in_box(
            i, j, k, boxes, rows[ri, 1], sk):
        v = pass_input(i, j, k, grid_m[i, j, k], first, grid_mv, v_in, gravity, dt, damp)
        if last != 0:
            v = wall_velocity(v, i, j, k, v_out.shape[0], v_out.shape[1], v_out.shape[2], bound, wall_mu)
        v_out[i, j, k] = v


@wp.func
def contact_node(a0: int, a1: int, a2: int, boxes: wp.array3d(dtype=int), step: int, sk: int,
                 bounds: wp.array2d(dtype=int), r: int) -> wp.vec3i:
    """Thread (a0, a1, a2) of a launch over shape sk's reach box cut by the particles' node range."""
    n = bounds_node(a0, a1, a2, bounds, r)
    return wp.vec3i(wp.max(boxes[step, sk, 0], n[0] - a0) + a0, wp.max(boxes[step, sk, 1], n[1] - a1) + a1,
                    wp.max(boxes[step, sk, 2], n[2] - a2) + a2)


@wp.func
def in_contact_range(n: wp.vec3i, boxes: wp.array3d(dtype=int), step: int, sk: int, bounds: wp.array2d(dtype=int),
                     r: int, nx: int, ny: int, nz: int) -> bool:
    return (n[0] <= boxes[step, sk, 3] and n[1] <= boxes[step, sk, 4] and n[2] <= boxes[step, sk, 5]
            and in_bounds(n, bounds, r, nx, ny, nz))


@wp.kernel
def contact_mask(grid_m: wp.array3d(dtype=float), lo: wp.vec3, dx: float, poses: wp.array2d(dtype=wp.transform),
                 rows: wp.array2d(dtype=int), ri: int, c: int, shape_xf: wp.transform, kind: int, a: wp.vec4,
                 vol: wp.array3d(dtype=float), vlo: wp.vec3, vinv: float, softness: float,
                 boxes: wp.array3d(dtype=int), sk: int, bounds: wp.array2d(dtype=int), near: wp.array3d(dtype=int)):
    """near = 1 at the nodes of collide_contact's range where contact_velocity acts (a node with
    mass inside the shape or in its contact layer), else 0: not on the tape, so that the adjoint of
    collide_contact skips the contact (signed distance, normal) at every other node."""
    a0, a1, a2 = wp.tid()
    step = rows[ri, 1]
    n = contact_node(a0, a1, a2, boxes, step, sk, bounds, rows[ri, 0])
    if in_contact_range(n, boxes, step, sk, bounds, rows[ri, 0], near.shape[0], near.shape[1], near.shape[2]):
        flag = int(0)
        if grid_m[n[0], n[1], n[2]] > 1.0e-15:
            xw = lo + wp.vec3(float(n[0]), float(n[1]), float(n[2])) * dx
            # as in contact_velocity, whose influence is positive exactly here
            Xs = wp.transform_multiply(poses[rows[ri, 0], c], shape_xf)
            phi = shape_sdf(kind, wp.transform_point(wp.transform_inverse(Xs), xw), a, vol, vlo, vinv)
            if phi <= 0.0 or (softness > 0.0 and phi < 4.0 * softness):
                flag = 1
        near[n[0], n[1], n[2]] = flag


@wp.kernel
def collide_contact(grid_m: wp.array3d(dtype=float), grid_mu: wp.array3d(dtype=float),
                    v_in: wp.array3d(dtype=wp.vec3), v_out: wp.array3d(dtype=wp.vec3),
                    first: int, grid_mv: wp.array3d(dtype=wp.vec3), gravity: wp.vec3, dt: float, damp: float,
                    last: int, bound: int, wall_mu: float,
                    lo: wp.vec3, dx: float, poses: wp.array2d(dtype=wp.transform),
                    twists: wp.array2d(dtype=wp.spatial_vector), rows: wp.array2d(dtype=int), ri: int, c: int,
                    shape_xf: wp.transform, kind: int, a: wp.vec4, vol: wp.array3d(dtype=float), vlo: wp.vec3,
                    vinv: float, friction: float, softness: float, stick_depth: float, boxes: wp.array3d(dtype=int),
                    sk: int, impulse: wp.array(dtype=wp.vec3), ang_impulse: wp.array(dtype=wp.vec3),
                    work: wp.array(dtype=float), bounds: wp.array2d(dtype=int), near: wp.array3d(dtype=int)):
    """``collide`` at the nodes of shape ``sk``'s reach box that the particles reach (``bounds``):
    launched over the largest such range of a rollout, each thread offset by this substep's corner
    (so one CUDA graph fits every segment). ``near``: contact_mask's output for this pass."""
    a0, a1, a2 = wp.tid()
    step = rows[ri, 1]
    n = contact_node(a0, a1, a2, boxes, step, sk, bounds, rows[ri, 0])
    i = n[0]
    j = n[1]
    k = n[2]
    if in_contact_range(n, boxes, step, sk, bounds, rows[ri, 0], v_out.shape[0], v_out.shape[1], v_out.shape[2]):
        m = grid_m[i, j, k]
        v = pass_input(i, j, k, m, first, grid_mv, v_in, gravity, dt, damp)
        if near[i, j, k] != 0:  # else contact_velocity would return v: its adjoint is skipped there
            xw = lo + wp.vec3(float(i), float(j), float(k)) * dx
            v = contact_velocity(v, m, grid_mu[i, j, k], xw, poses[rows[ri, 0], c], twists[step, c], shape_xf, kind,
                                 a, vol, vlo, vinv, dx, friction, softness, stick_depth, c, impulse, ang_impulse, work)
        if last != 0:
            v = wall_velocity(v, i, j, k, v_out.shape[0], v_out.shape[1], v_out.shape[2], bound, wall_mu)
        v_out[i, j, k] = v


@wp.kernel
def push_out(x_in: wp.array(dtype=wp.vec3), v_in: wp.array(dtype=wp.vec3), poses: wp.array2d(dtype=wp.transform),
             twists: wp.array2d(dtype=wp.spatial_vector), rows: wp.array2d(dtype=int), ri: int, c: int, dt: float,
             shape_xf: wp.transform, kind: int, a: wp.vec4, vol: wp.array3d(dtype=float), vlo: wp.vec3,
             vinv: float, h: float, x_out: wp.array(dtype=wp.vec3), v_out: wp.array(dtype=wp.vec3)):
    """Particles that ended a substep inside a collider go back to its surface.

    The grid alone cannot hold material out of a solid thinner than about two cells (a knife
    blade, a slicer wheel): this is what makes such a tool part the material."""
    p = wp.tid()
    x = x_in[p]
    v = v_in[p]
    # the collider's pose at the end of the substep
    X0 = poses[rows[ri, 0], c]
    tw = twists[rows[ri, 1], c]
    w = wp.spatial_bottom(tw)
    dq = (wp.quat(w[0], w[1], w[2], 0.0) * wp.transform_get_rotation(X0)) * (0.5 * dt)
    q0 = wp.transform_get_rotation(X0)
    q1 = wp.normalize(wp.quat(q0[0] + dq[0], q0[1] + dq[1], q0[2] + dq[2], q0[3] + dq[3]))
    X = wp.transform(wp.transform_get_translation(X0) + dt * wp.spatial_top(tw), q1)
    Xs = wp.transform_multiply(X, shape_xf)
    pl = wp.transform_point(wp.transform_inverse(Xs), x)
    phi = shape_sdf(kind, pl, a, vol, vlo, vinv)
    if phi < 0.0:
        n = wp.transform_vector(Xs, shape_normal(kind, pl, a, vol, vlo, vinv, h))
        x = x - phi * n
        vc = wp.spatial_top(tw) + wp.cross(w, x - wp.transform_get_translation(X))
        vrel = v - vc
        vn = wp.dot(vrel, n)
        if vn < 0.0:
            v = vc + (vrel - vn * n)
    x_out[p] = x
    v_out[p] = v


@wp.kernel
def g2p(x: wp.array(dtype=wp.vec3), F: wp.array(dtype=wp.mat33), grid_v: wp.array3d(dtype=wp.vec3),
        model: wp.array(dtype=int), mu: wp.array(dtype=float), lam: wp.array(dtype=float),
        ys: wp.array(dtype=float), alpha: wp.array(dtype=float),
        lo: wp.vec3, inv_dx: float, dt: float,
        x_out: wp.array(dtype=wp.vec3), v_out: wp.array(dtype=wp.vec3), C_out: wp.array(dtype=wp.mat33),
        F_out: wp.array(dtype=wp.mat33)):
    p = wp.tid()
    xg = (x[p] - lo) * inv_dx
    b = base_node(xg, grid_v.shape[0], grid_v.shape[1], grid_v.shape[2])
    fx = xg - wp.vec3(float(b[0]), float(b[1]), float(b[2]))
    W = bspline(fx)
    nv = wp.vec3(0.0, 0.0, 0.0)
    nC = zero33()
    for i in range(3):
        for j in range(3):
            for k in range(3):
                w = W[i, 0] * W[j, 1] * W[k, 2]
                gv = grid_v[b[0] + i, b[1] + j, b[2] + k]
                dpos = wp.vec3(float(i), float(j), float(k)) - fx
                nv = nv + w * gv
                nC = nC + (4.0 * inv_dx * w) * wp.outer(gv, dpos)
    x_out[p] = x[p] + dt * nv
    v_out[p] = nv
    C_out[p] = nC
    Ft = (eye33() + dt * nC) * F[p]
    F_out[p] = plastic_return(model[p], Ft, mu[p], lam[p], ys[p], alpha[p])


@wp.kernel
def integrate_poses(poses: wp.array2d(dtype=wp.transform), twists: wp.array2d(dtype=wp.spatial_vector),
                    rows: wp.array2d(dtype=int), ri: int, dt: float):
    c = wp.tid()
    row = rows[ri, 0]
    X = poses[row, c]
    tw = twists[rows[ri, 1], c]
    p = wp.transform_get_translation(X) + dt * wp.spatial_top(tw)
    q = wp.transform_get_rotation(X)
    w = wp.spatial_bottom(tw)
    # first-order quaternion update, smooth at zero angular velocity, then renormalised
    dq = (wp.quat(w[0], w[1], w[2], 0.0) * q) * (0.5 * dt)
    q2 = wp.normalize(wp.quat(q[0] + dq[0], q[1] + dq[1], q[2] + dq[2], q[3] + dq[3]))
    poses[row + 1, c] = wp.transform(p, q2)


@wp.kernel
def advance_rows(rows: wp.array2d(dtype=int)):
    """Move the substep cursor on by one pose row, on the device, so that a captured CUDA graph
    of several substeps reads a new row in each."""
    rows[0, 0] = rows[0, 0] + 1


@wp.kernel
def state_health(x: wp.array(dtype=wp.vec3), v: wp.array(dtype=wp.vec3), out: wp.array(dtype=float)):
    """out[0]: max particle speed, out[1]: count of non-finite particles."""
    p = wp.tid()
    s = wp.length(v[p])
    xs = x[p][0] + x[p][1] + x[p][2]
    # comparisons are false for NaN (warp 1.0.2 kernels have no isnan/isinf)
    if not (s <= 1.0e30) or not (xs <= 1.0e30 and xs >= -1.0e30):
        wp.atomic_add(out, 1, 1.0)
    else:
        wp.atomic_max(out, 0, s)


@wp.kernel
def points_sdf(points: wp.array(dtype=wp.vec3), xf: wp.transform, kind: int, a: wp.vec4,
               vol: wp.array3d(dtype=float), vlo: wp.vec3, vinv: float, out: wp.array(dtype=float)):
    p = wp.tid()
    pl = wp.transform_point(wp.transform_inverse(xf), points[p])
    out[p] = shape_sdf(kind, pl, a, vol, vlo, vinv)


# ------------------------------------------------------------------------------ host helpers
def wp_quat(q_wxyz) -> wp.quat:
    w, x, y, z = (float(c) for c in q_wxyz)
    return wp.quat(x, y, z, w)


def wp_transform(pos, quat_wxyz) -> wp.transform:
    return wp.transform(wp.vec3(*(float(c) for c in pos)), wp_quat(quat_wxyz))


def shape_volume(shape, device) -> tuple[wp.array, wp.vec3, float]:
    """The SDF grid of a mesh shape, or a 2^3 placeholder array for primitives (never read)."""
    if shape.kind == "mesh":
        return (wp.array(shape.volume, dtype=float, device=device), wp.vec3(*shape.volume_lo), 1.0 / shape.voxel)
    return wp.zeros((2, 2, 2), dtype=float, device=device), wp.vec3(0.0, 0.0, 0.0), 1.0


def shape_kind(shape) -> int:
    return SHAPE_IDS[shape.kind]


def eval_shape_sdf(shape, points: np.ndarray, frame_pos=(0, 0, 0), frame_quat=(1, 0, 0, 0),
                   device=None) -> np.ndarray:
    """Signed distance of world points to ``shape`` placed in a frame (pos, quat w-x-y-z)."""
    from .init import ensure_warp

    ensure_warp()
    if device is None:  # a CUDA-only warp build (no CPU compiler) evaluates on the GPU
        device = "cpu" if wp.is_cpu_available() else wp.get_preferred_device()
    if len(points) == 0:
        return np.zeros(0, np.float32)
    vol, vlo, vinv = shape_volume(shape, device)
    xf = wp.transform_multiply(wp_transform(frame_pos, frame_quat), wp_transform(shape.pos, shape.quat))
    pts = wp.array(np.asarray(points, np.float32).reshape(-1, 3), dtype=wp.vec3, device=device)
    out = wp.zeros(len(points), dtype=float, device=device)
    wp.launch(points_sdf, dim=len(points), inputs=[pts, xf, shape_kind(shape), wp.vec4(*shape.params), vol, vlo, vinv, out],
              device=device)
    return out.numpy()
