"""Hand-written adjoints of the particle transfers (p2g, g2p), recorded on the tape in their place.

warp's generated adjoint of a kernel replays its whole forward body, then reverses it: for the
27-node transfers that cost 5-7x their forward. Here the reverse of each transfer is a kernel of
its own that reads the forward's inputs and outputs (the substep's states are kept per segment),
so nothing is replayed but the B-spline weights:

- p2g: the adjoint grids are *gathered* at the particle's 27 nodes (no atomics);
- g2p: the particle's adjoints are *scattered* to the 27 nodes' velocity adjoints (atomics).

The per-particle constitutive parts stay warp's autodiff, as two small kernels whose adjoints
are launched here: the Kirchhoff stress of p2g, and g2p's trial F = (I + dt C_out) F and its
plastic return (the von Mises / Drucker-Prager SVD), since C_out is exactly the gathered C.
So those gradients are warp's own, and the transfers' differ from warp's only by the order of
float32 sums (tests/sim/test_adjoints.py compares the two paths).
No ``from __future__ import annotations`` here: warp 1.0.2 reads the kernels' type hints as objects.
"""
import warp as wp

from .kernels import base_node, bspline, bspline_grad, eye33, kirchhoff, plastic_return, zero33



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


@wp.kernel
def p2g_adjoint(x: wp.array(dtype=wp.vec3), v: wp.array(dtype=wp.vec3), C: wp.array(dtype=wp.mat33),
                F: wp.array(dtype=wp.mat33), mass: wp.array(dtype=float), vol: wp.array(dtype=float),
                model: wp.array(dtype=int), mu: wp.array(dtype=float), lam: wp.array(dtype=float),
                visc: wp.array(dtype=float), fric: wp.array(dtype=float),
                lo: wp.vec3, inv_dx: float, dt: float,
                adj_grid_mv: wp.array3d(dtype=wp.vec3), adj_grid_m: wp.array3d(dtype=float),
                adj_grid_mu: wp.array3d(dtype=float),
                adj_x: wp.array(dtype=wp.vec3), adj_v: wp.array(dtype=wp.vec3), adj_C: wp.array(dtype=wp.mat33),
                adj_tau: wp.array(dtype=wp.mat33)):
    """Reverse of p2g (p2g.py): accumulates into adj_x, adj_v, adj_C; writes dL/dtau for ``stress``."""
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
    g_mv = wp.vec3(0.0, 0.0, 0.0)
    g_affine = zero33()
    g_fx = wp.vec3(0.0, 0.0, 0.0)
    for i in range(3):
        for j in range(3):
            for k in range(3):
                w = W[i, 0] * W[j, 1] * W[k, 2]
                gw = wp.vec3(dW[i, 0] * W[j, 1] * W[k, 2], W[i, 0] * dW[j, 1] * W[k, 2], W[i, 0] * W[j, 1] * dW[k, 2])
                dpos = (wp.vec3(float(i), float(j), float(k)) - fx) * dx
                a_mv = adj_grid_mv[b[0] + i, b[1] + j, b[2] + k]
                a_w = (wp.dot(a_mv, mv + affine * dpos) + adj_grid_m[b[0] + i, b[1] + j, b[2] + k] * m
                       + adj_grid_mu[b[0] + i, b[1] + j, b[2] + k] * mf)
                g_mv = g_mv + w * a_mv
                g_affine = g_affine + w * wp.outer(a_mv, dpos)
                g_fx = g_fx + a_w * gw
    # dpos's own share, summed outside the loop: sum_n w_n dx affine^T a_mv_n = dx affine^T g_mv
    g_fx = g_fx - dx * (wp.transpose(affine) * g_mv)
    adj_x[p] = adj_x[p] + g_fx * inv_dx
    adj_v[p] = adj_v[p] + m * g_mv
    adj_C[p] = adj_C[p] + m * g_affine
    adj_tau[p] = s * g_affine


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
    nv = wp.vec3(0.0, 0.0, 0.0)
    g_fx = wp.vec3(0.0, 0.0, 0.0)
    for i in range(3):
        for j in range(3):
            for k in range(3):
                w = W[i, 0] * W[j, 1] * W[k, 2]
                gw = wp.vec3(dW[i, 0] * W[j, 1] * W[k, 2], W[i, 0] * dW[j, 1] * W[k, 2], W[i, 0] * W[j, 1] * dW[k, 2])
                gv = grid_v[b[0] + i, b[1] + j, b[2] + k]
                dpos = wp.vec3(float(i), float(j), float(k)) - fx
                kw = 4.0 * inv_dx * w
                a_C_dpos = a_nC * dpos
                wp.atomic_add(adj_grid_v, b[0] + i, b[1] + j, b[2] + k, w * a_nv + kw * a_C_dpos)
                a_w = wp.dot(gv, a_nv) + 4.0 * inv_dx * wp.dot(gv, a_C_dpos)
                g_fx = g_fx + a_w * gw
                nv = nv + w * gv
    # dpos's own share, summed outside the loop: sum_n 4 inv_dx w_n a_nC^T gv_n = 4 inv_dx a_nC^T nv
    g_fx = g_fx - (4.0 * inv_dx) * (wp.transpose(a_nC) * nv)
    adj_x[p] = adj_x[p] + a_x + g_fx * inv_dx
