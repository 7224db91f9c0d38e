"""The particle-to-grid scatter of the MLS-MPM, in a warp module of its own.

Its 3x3x3 node loops stay rolled (``max_unroll`` 1 for this module only): warp's adjoint of the
27-fold unrolled body cost 9-10x its forward on the CPU, the rolled loop's about half that, for
the same forward time (the C compiler still unrolls the forward). That is exact here because the
loop carries no variable: it only scatters by atomics. g2p's loops accumulate sums and stay
unrolled in kernels.py (rolled, its gradients failed the finite-difference tests).
No ``from __future__ import annotations`` here: warp 1.0.2 reads the kernels' type hints as objects.
"""
import warp as wp

from .kernels import base_node, bspline, kirchhoff

wp.set_module_options({"max_unroll": 1})


@wp.kernel
def p2g(x: wp.array(dtype=wp.vec3), v: wp.array(dtype=wp.vec3), C: wp.array(dtype=wp.mat33),
        F: wp.array(dtype=wp.mat33), mass: wp.array(dtype=float), vol: wp.array(dtype=float),
        model: wp.array(dtype=int), mu: wp.array(dtype=float), lam: wp.array(dtype=float),
        visc: wp.array(dtype=float), fric: wp.array(dtype=float),
        lo: wp.vec3, inv_dx: float, dt: float,
        grid_mv: wp.array3d(dtype=wp.vec3), grid_m: wp.array3d(dtype=float), grid_mu: wp.array3d(dtype=float)):
    p = wp.tid()
    xg = (x[p] - lo) * inv_dx
    b = base_node(xg, grid_m.shape[0], grid_m.shape[1], grid_m.shape[2])
    fx = xg - wp.vec3(float(b[0]), float(b[1]), float(b[2]))
    W = bspline(fx)
    m = mass[p]
    Cp = C[p]
    tau = kirchhoff(model[p], F[p], Cp, mu[p], lam[p], visc[p])
    affine = (-dt * vol[p] * 4.0 * inv_dx * inv_dx) * tau + m * Cp
    mv = m * v[p]
    mf = m * fric[p]
    dx = 1.0 / inv_dx
    for i in range(3):
        for j in range(3):
            for k in range(3):
                w = W[i, 0] * W[j, 1] * W[k, 2]
                dpos = (wp.vec3(float(i), float(j), float(k)) - fx) * dx
                wp.atomic_add(grid_mv, b[0] + i, b[1] + j, b[2] + k, w * (mv + affine * dpos))
                wp.atomic_add(grid_m, b[0] + i, b[1] + j, b[2] + k, w * m)
                wp.atomic_add(grid_mu, b[0] + i, b[1] + j, b[2] + k, w * mf)
