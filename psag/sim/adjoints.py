"""Hand-written adjoints of the particle transfers (p2g, g2p) and of the grid pass, recorded on
the tape in their place.

warp's generated adjoint of a kernel replays its whole forward body, then reverses it: for the
27-node transfers that cost 5-7x their forward. Here the reverse of each transfer is a kernel of
its own that reads the forward's inputs and outputs (the substep's states are kept per segment),
so nothing is replayed but the B-spline weights:

- p2g: the adjoint grids are *gathered* at the particle's 27 nodes (no atomics), and the
  neo-Hookean stress (elastic, von Mises) is reversed in the same kernel;
- g2p: the particle's adjoints are *scattered* to the 27 nodes' velocity adjoints (atomics);
- the grid pass (``collide``) outside a collider's reach box: the node velocity from the momentum
  and the walls reversed by hand, at nodes with mass only (an empty node's velocity is a constant
  zero); inside the box, warp's adjoint of ``collide_contact`` (the contact) runs over the box only.

The other constitutive parts stay warp's autodiff, as two small kernels whose adjoints are
launched here: the Kirchhoff stress of the other models (Drucker-Prager, fluid), and g2p's trial
F = (I + dt C_out) F and its plastic return (the von Mises / Drucker-Prager SVD), since C_out is
exactly the gathered C. The hand reverses differ from warp's only by float32 rounding
(tests/sim/test_adjoints.py compares the two paths).
No ``from __future__ import annotations`` here: warp 1.0.2 reads the kernels' type hints as objects.
"""
import warp as wp

from .kernels import (ELASTIC, VON_MISES, base_node, bounds_node, bspline, bspline_grad, coulomb, eye33, in_bounds,
                      in_box, kirchhoff, pass_input, plastic_return, zero33)


@wp.kernel
def stress(F: wp.array(dtype=wp.mat33), C: wp.array(dtype=wp.mat33), model: wp.array(dtype=int),
           mu: wp.array(dtype=float), lam: wp.array(dtype=float), visc: wp.array(dtype=float),
           tau: wp.array(dtype=wp.mat33)):
    """p2g's Kirchhoff stress alone: launched only as an adjoint (dL/dtau -> F, C, mu, lam, visc)."""
    p = wp.tid()
    tau[p] = kirchhoff(model[p], F[p], C[p], mu[p], lam[p], visc[p])


@wp.kernel
def plastic(C_out: wp.array(dtype=wp.mat33), F: wp.array(dtype=wp.mat33), model: wp.array(dtype=int),
            mu: wp.array(dtype=float), lam: wp.array(dtype=float), ys: wp.array(dtype=float),
            alpha: wp.array(dtype=float), dt: float, F_out: wp.array(dtype=wp.mat33)):
    """g2p's last line, from its outputs: launched only as an adjoint (dL/dF_out -> C_out, F, mu, ...)."""
    p = wp.tid()
    Ft = (eye33() + dt * C_out[p]) * F[p]
    F_out[p] = plastic_return(model[p], Ft, mu[p], lam[p], ys[p], alpha[p])


@wp.func
def neo_hookean_adjoint(p: int, F: wp.mat33, mu: float, lam: float, G: wp.mat33, adj_F: wp.array(dtype=wp.mat33),
                        adj_mu: wp.array(dtype=float), adj_lam: wp.array(dtype=float)):
    """Reverse of kernels.kirchhoff for elastic and von Mises, tau = mu (F F^T - I) + lam log(J) I
    with J = max(det F, 1e-4): dL/dtau = G to particle p's F, mu and lambda."""
    Jr = wp.determinant(F)
    J = wp.max(Jr, 1.0e-4)
    trG = G[0, 0] + G[1, 1] + G[2, 2]
    gF = mu * ((G + wp.transpose(G)) * F)
    if Jr > 1.0e-4:  # d det F / dF: the cofactor matrix
        cof = wp.mat33(F[1, 1] * F[2, 2] - F[1, 2] * F[2, 1], F[1, 2] * F[2, 0] - F[1, 0] * F[2, 2],
                       F[1, 0] * F[2, 1] - F[1, 1] * F[2, 0],
                       F[0, 2] * F[2, 1] - F[0, 1] * F[2, 2], F[0, 0] * F[2, 2] - F[0, 2] * F[2, 0],
                       F[0, 1] * F[2, 0] - F[0, 0] * F[2, 1],
                       F[0, 1] * F[1, 2] - F[0, 2] * F[1, 1], F[0, 2] * F[1, 0] - F[0, 0] * F[1, 2],
                       F[0, 0] * F[1, 1] - F[0, 1] * F[1, 0])
        gF = gF + (lam * trG / J) * cof
    adj_F[p] = adj_F[p] + gF
    adj_mu[p] = adj_mu[p] + wp.ddot(G, F * wp.transpose(F) - eye33())
    adj_lam[p] = adj_lam[p] + trG * wp.log(J)


@wp.kernel
def p2g_adjoint(x: wp.array(dtype=wp.vec3), v: wp.array(dtype=wp.vec3), C: wp.array(dtype=wp.mat33),
                F: wp.array(dtype=wp.mat33), mass: wp.array(dtype=float), vol: wp.array(dtype=float),
                model: wp.array(dtype=int), mu: wp.array(dtype=float), lam: wp.array(dtype=float),
                visc: wp.array(dtype=float), fric: wp.array(dtype=float),
                lo: wp.vec3, inv_dx: float, dt: float,
                adj_grid_mv: wp.array3d(dtype=wp.vec3), adj_grid_m: wp.array3d(dtype=float),
                adj_grid_mu: wp.array3d(dtype=float),
                adj_x: wp.array(dtype=wp.vec3), adj_v: wp.array(dtype=wp.vec3), adj_C: wp.array(dtype=wp.mat33),
                adj_F: wp.array(dtype=wp.mat33), adj_mu: wp.array(dtype=float), adj_lam: wp.array(dtype=float),
                adj_tau: wp.array(dtype=wp.mat33)):
    """Reverse of p2g (p2g.py): accumulates into adj_x, adj_v, adj_C, and for the neo-Hookean
    stress (elastic, von Mises) into adj_F, adj_mu, adj_lam; writes dL/dtau for ``stress`` for the
    other models (zero for these)."""
    p = wp.tid()
    xg = (x[p] - lo) * inv_dx
    b = base_node(xg, adj_grid_m.shape[0], adj_grid_m.shape[1], adj_grid_m.shape[2])
    fx = xg - wp.vec3(float(b[0]), float(b[1]), float(b[2]))
    W = bspline(fx)
    dW = bspline_grad(fx)
    m = mass[p]
    Cp = C[p]
    tau = kirchhoff(model[p], F[p], Cp, mu[p], lam[p], visc[p])
    s = -dt * vol[p] * 4.0 * inv_dx * inv_dx
    affine = s * tau + m * Cp
    mv = m * v[p]
    mf = m * fric[p]
    dx = 1.0 / inv_dx
    # mv + affine dpos_n at node (i, j, k), dpos_n = ((i, j, k) - fx) dx, as base + i c0 + j c1 + k c2;
    # the weights w_n and their gradients are products over the axes, so every sum over the 27 nodes
    # is taken axis by axis (k, then j, then i): no per-node weight gradient or outer product
    c0 = dx * wp.vec3(affine[0, 0], affine[1, 0], affine[2, 0])
    c1 = dx * wp.vec3(affine[0, 1], affine[1, 1], affine[2, 1])
    c2 = dx * wp.vec3(affine[0, 2], affine[1, 2], affine[2, 2])
    base = mv - dx * (affine * fx)
    g_mv = wp.vec3(0.0, 0.0, 0.0)  # sum_n w_n a_mv_n
    s0 = wp.vec3(0.0, 0.0, 0.0)  # sum_n w_n i a_mv_n, and j, k: the columns of sum_n w_n a_mv_n (i, j, k)^T
    s1 = wp.vec3(0.0, 0.0, 0.0)
    s2 = wp.vec3(0.0, 0.0, 0.0)
    g_fx = wp.vec3(0.0, 0.0, 0.0)  # sum_n a_w_n dw_n/dfx
    for i in range(3):
        e_jk = float(0.0)  # sums over j, k of a_w W_j W_k, of a_w dW_j W_k, of a_w W_j dW_k
        e_Jk = float(0.0)
        e_jK = float(0.0)
        a_jk = wp.vec3(0.0, 0.0, 0.0)  # sums over j, k of W_j W_k a_mv, of j W_j W_k a_mv, of W_j k W_k a_mv
        a_Jk = wp.vec3(0.0, 0.0, 0.0)
        a_jK = wp.vec3(0.0, 0.0, 0.0)
        for j in range(3):
            e_k = float(0.0)
            e_K = float(0.0)
            a_k = wp.vec3(0.0, 0.0, 0.0)
            a_K = wp.vec3(0.0, 0.0, 0.0)
            for k in range(3):
                a_mv = adj_grid_mv[b[0] + i, b[1] + j, b[2] + k]
                a_w = (wp.dot(a_mv, base + float(i) * c0 + float(j) * c1 + float(k) * c2)
                       + adj_grid_m[b[0] + i, b[1] + j, b[2] + k] * m + adj_grid_mu[b[0] + i, b[1] + j, b[2] + k] * mf)
                e_k = e_k + W[k, 2] * a_w
                e_K = e_K + dW[k, 2] * a_w
                a_k = a_k + W[k, 2] * a_mv
                a_K = a_K + (float(k) * W[k, 2]) * a_mv
            e_jk = e_jk + W[j, 1] * e_k
            e_Jk = e_Jk + dW[j, 1] * e_k
            e_jK = e_jK + W[j, 1] * e_K
            a_jk = a_jk + W[j, 1] * a_k
            a_Jk = a_Jk + (float(j) * W[j, 1]) * a_k
            a_jK = a_jK + W[j, 1] * a_K
        g_fx = g_fx + wp.vec3(dW[i, 0] * e_jk, W[i, 0] * e_Jk, W[i, 0] * e_jK)
        g_mv = g_mv + W[i, 0] * a_jk
        s0 = s0 + (float(i) * W[i, 0]) * a_jk
        s1 = s1 + W[i, 0] * a_Jk
        s2 = s2 + W[i, 0] * a_jK
    # sum_n w_n a_mv_n dpos_n^T = dx (sum_n w_n a_mv_n (i, j, k)^T - g_mv fx^T)
    g_affine = dx * (wp.mat33(s0[0], s1[0], s2[0], s0[1], s1[1], s2[1], s0[2], s1[2], s2[2]) - wp.outer(g_mv, fx))
    # dpos's own share: sum_n w_n dx affine^T a_mv_n = dx affine^T g_mv
    g_fx = g_fx - dx * (wp.transpose(affine) * g_mv)
    adj_x[p] = adj_x[p] + g_fx * inv_dx
    adj_v[p] = adj_v[p] + m * g_mv
    adj_C[p] = adj_C[p] + m * g_affine
    G = s * g_affine
    if model[p] == ELASTIC or model[p] == VON_MISES:
        adj_tau[p] = zero33()
        neo_hookean_adjoint(p, F[p], mu[p], lam[p], G, adj_F, adj_mu, adj_lam)
    else:
        adj_tau[p] = G



@wp.kernel
def g2p_adjoint(x: wp.array(dtype=wp.vec3), grid_v: wp.array3d(dtype=wp.vec3), lo: wp.vec3, inv_dx: float,
                dt: float, adj_x_out: wp.array(dtype=wp.vec3), adj_v_out: wp.array(dtype=wp.vec3),
                adj_C_out: wp.array(dtype=wp.mat33),
                adj_x: wp.array(dtype=wp.vec3), adj_grid_v: wp.array3d(dtype=wp.vec3)):
    """Reverse of g2p's gather (kernels.py), after ``plastic``'s adjoint has added F_out's share to
    adj_C_out. Accumulates into adj_x and (atomically) adj_grid_v."""
    p = wp.tid()
    xg = (x[p] - lo) * inv_dx
    b = base_node(xg, grid_v.shape[0], grid_v.shape[1], grid_v.shape[2])
    fx = xg - wp.vec3(float(b[0]), float(b[1]), float(b[2]))
    W = bspline(fx)
    dW = bspline_grad(fx)
    a_x = adj_x_out[p]
    a_nv = dt * a_x + adj_v_out[p]
    a_nC = adj_C_out[p]
    # node n's velocity adjoint is w_n q_n, q_n = a_nv + 4 inv_dx a_nC dpos_n, dpos_n = (i, j, k) - fx:
    # q_n = base + i d0 + j d1 + k d2; and dL/dw_n = gv_n . q_n, summed axis by axis as in p2g_adjoint
    r = 4.0 * inv_dx
    d0 = r * wp.vec3(a_nC[0, 0], a_nC[1, 0], a_nC[2, 0])
    d1 = r * wp.vec3(a_nC[0, 1], a_nC[1, 1], a_nC[2, 1])
    d2 = r * wp.vec3(a_nC[0, 2], a_nC[1, 2], a_nC[2, 2])
    base = a_nv - r * (a_nC * fx)
    nv = wp.vec3(0.0, 0.0, 0.0)
    g_fx = wp.vec3(0.0, 0.0, 0.0)
    for i in range(3):
        e_jk = float(0.0)
        e_Jk = float(0.0)
        e_jK = float(0.0)
        for j in range(3):
            e_k = float(0.0)
            e_K = float(0.0)
            wij = W[i, 0] * W[j, 1]
            for k in range(3):
                w = wij * W[k, 2]
                q = base + float(i) * d0 + float(j) * d1 + float(k) * d2
                gv = grid_v[b[0] + i, b[1] + j, b[2] + k]
                wp.atomic_add(adj_grid_v, b[0] + i, b[1] + j, b[2] + k, w * q)
                a_w = wp.dot(gv, q)
                e_k = e_k + W[k, 2] * a_w
                e_K = e_K + dW[k, 2] * a_w
                nv = nv + w * gv
            e_jk = e_jk + W[j, 1] * e_k
            e_Jk = e_Jk + dW[j, 1] * e_k
            e_jK = e_jK + W[j, 1] * e_K
        g_fx = g_fx + wp.vec3(dW[i, 0] * e_jk, W[i, 0] * e_Jk, W[i, 0] * e_jK)
    # dpos's own share, summed outside the loop: sum_n 4 inv_dx w_n a_nC^T gv_n = 4 inv_dx a_nC^T nv
    g_fx = g_fx - r * (wp.transpose(a_nC) * nv)
    adj_x[p] = adj_x[p] + a_x + g_fx * inv_dx


@wp.func
def coulomb_adjoint(vrel: wp.vec3, n: wp.vec3, mu: float, adj_out: wp.vec3) -> wp.vec3:
    """Reverse of kernels.coulomb at ``vrel`` (``n`` and ``mu`` constants: the walls')."""
    vn = wp.dot(vrel, n)
    adj = adj_out
    if vn < 0.0:
        vt = vrel - vn * n
        vt_len = wp.length(vt)
        d = vt_len + 1.0e-12
        s = 1.0 + mu * vn / d
        adj_vt = wp.max(0.0, s) * adj_out
        adj_vn = float(0.0)
        if s >= 0.0:  # where warp's max(0, s) passes its adjoint to s
            adj_s = wp.dot(vt, adj_out)
            adj_vn = mu / d * adj_s
            if vt_len > 0.0:
                adj_vt = adj_vt - (mu * vn / (d * d) * adj_s / vt_len) * vt
        adj_vn = adj_vn - wp.dot(adj_vt, n)
        adj = adj_vt + adj_vn * n
    return adj


@wp.func
def wall_velocity_adjoint(v: wp.vec3, i: int, j: int, k: int, nx: int, ny: int, nz: int, bound: int, mu: float,
                          adj_out: wp.vec3) -> wp.vec3:
    """Reverse of kernels.wall_velocity at ``v``: its up to six Coulomb walls replayed, then reversed."""
    ex = wp.vec3(1.0, 0.0, 0.0)
    ey = wp.vec3(0.0, 1.0, 0.0)
    ez = wp.vec3(0.0, 0.0, 1.0)
    v1 = v
    if i < bound:
        v1 = coulomb(v, ex, mu)
    v2 = v1
    if i >= nx - bound:
        v2 = coulomb(v1, -ex, mu)
    v3 = v2
    if j < bound:
        v3 = coulomb(v2, ey, mu)
    v4 = v3
    if j >= ny - bound:
        v4 = coulomb(v3, -ey, mu)
    v5 = v4
    if k < bound:
        v5 = coulomb(v4, ez, mu)
    adj = adj_out
    if k >= nz - bound:
        adj = coulomb_adjoint(v5, -ez, mu, adj)
    if k < bound:
        adj = coulomb_adjoint(v4, ez, mu, adj)
    if j >= ny - bound:
        adj = coulomb_adjoint(v3, -ey, mu, adj)
    if j < bound:
        adj = coulomb_adjoint(v2, ey, mu, adj)
    if i >= nx - bound:
        adj = coulomb_adjoint(v1, -ex, mu, adj)
    if i < bound:
        adj = coulomb_adjoint(v, ex, mu, adj)
    return adj


@wp.kernel
def collide_free_adjoint(grid_m: wp.array3d(dtype=float), v_in: wp.array3d(dtype=wp.vec3), first: int,
                         grid_mv: wp.array3d(dtype=wp.vec3), gravity: wp.vec3, dt: float, damp: float, last: int,
                         bound: int, wall_mu: float, rows: wp.array2d(dtype=int), ri: int,
                         boxes: wp.array3d(dtype=int), sk: int, bounds: wp.array2d(dtype=int),
                         adj_v_out: wp.array3d(dtype=wp.vec3), adj_grid_mv: wp.array3d(dtype=wp.vec3),
                         adj_grid_m: wp.array3d(dtype=float), adj_v_in: wp.array3d(dtype=wp.vec3)):
    """Reverse of kernels.collide_free, over the same nodes. Nodes without mass are skipped: their
    velocity is zero whatever the inputs (node_velocity), so nothing upstream of them gets a gradient."""
    a0, a1, a2 = wp.tid()
    n = bounds_node(a0, a1, a2, bounds, rows[ri, 0])
    i = n[0]
    j = n[1]
    k = n[2]
    if not in_bounds(n, bounds, rows[ri, 0], grid_m.shape[0], grid_m.shape[1], grid_m.shape[2]):
        return
    m = grid_m[i, j, k]
    if m > 1.0e-15 and not in_box(i, j, k, boxes, rows[ri, 1], sk):
        g = adj_v_out[i, j, k]
        if last != 0:
            v = pass_input(i, j, k, m, first, grid_mv, v_in, gravity, dt, damp)
            g = wall_velocity_adjoint(v, i, j, k, adj_v_out.shape[0], adj_v_out.shape[1], adj_v_out.shape[2],
                                      bound, wall_mu, g)
        if first != 0:  # v = (mv / m + dt gravity) damp
            a = damp * g
            adj_grid_mv[i, j, k] = adj_grid_mv[i, j, k] + a / m
            adj_grid_m[i, j, k] = adj_grid_m[i, j, k] - wp.dot(grid_mv[i, j, k], a) / (m * m)
        else:
            adj_v_in[i, j, k] = adj_v_in[i, j, k] + g
