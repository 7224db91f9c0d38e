"""The terms of Eq. 1 and their gradients (numpy; the engine supplies d state / d twist).

- C, contact: for a pair in contact at the goal (a collider and a material body), the KL divergence
  KL(q || p) between the PSAG's smoothed contact distribution q over the body's particles (a
  Gaussian of `sigma` around the PSAG's contact points, evaluated at the particles) and the twin's
  soft contact distribution p: p ~ exp(-softplus(phi / tau)), phi the particle's signed distance
  to the collider. Both depend on where the particles end, and both are differentiated.
- Separation (a cut): the body's particles are split into the PSAG's pieces by the plane halfway
  between their centroids; cost = sum over particle pairs across it closer than `gap` of
  (1 - d / gap)^2, divided by the smaller part's count (zero once the parts are `gap` apart).
- D, pose distance: |p - p_ref|^2 / l^2 + |theta|^2 per actuated node (theta the rotation vector of
  R R_ref^T) and |c - c_ref|^2 / l^2 per body centroid (where the PSAG sees the body, before its first
  split), averaged over the action steps. The poses
  are those in the receptacle's frame, which is rigid, so distances there equal these.
- E, energy: the work the actions do on the material, W_k = -T (f_k . v_k + tau_k . omega_k), f, tau
  the engine's wrench of the material on the tool (exactly the engine's work per step). Its gradient
  holds the wrench fixed (the engine differentiates states, not its wrench accumulator).
"""
from __future__ import annotations

import numpy as np
from scipy.spatial import cKDTree


def softplus(z: np.ndarray) -> np.ndarray:
    return np.logaddexp(0.0, z)


def sigmoid(z: np.ndarray) -> np.ndarray:
    return 0.5 * (1.0 + np.tanh(0.5 * z))


def target_distribution(x: np.ndarray, points: np.ndarray, sigma: float) -> tuple[np.ndarray, np.ndarray, float]:
    """q over particles x (n, 3): the PSAG's contact points smoothed by a Gaussian of std sigma
    (the nearest 8 points of each particle count); also the unnormalized weights' gradient in x
    (n, 3) and their sum, for differentiating through q."""
    k = min(8, len(points))
    d, idx = cKDTree(points).query(x, k=k)
    d, idx = d.reshape(len(x), k), idx.reshape(len(x), k)
    e = np.exp(-0.5 * (d / sigma) ** 2)
    w = e.sum(1) + 1e-12
    dw = -np.einsum("nk,nkj->nj", e, x[:, None, :] - points[idx]) / sigma ** 2
    return w / w.sum(), dw, float(w.sum())


def contact_kl(phi: np.ndarray, q: np.ndarray, tau: float, dw: np.ndarray | None = None, w_sum: float = 1.0):
    """KL(q || p) with p ~ exp(-softplus(phi / tau)); its gradient in phi and, when q's weight
    gradients dw (target_distribution) are given, its gradient in x through q (else zeros)."""
    logw = -softplus(phi / tau)
    logp = logw - np.logaddexp.reduce(logw)
    p = np.exp(logp)
    logq = np.log(np.maximum(q, 1e-300))
    kl = float(np.sum(q * (logq - logp)))
    dphi = (p - q) * (-sigmoid(phi / tau) / tau)
    if dw is None:
        return kl, dphi, np.zeros((len(phi), 3))
    g = logq - logp
    dkl_dw = (g - np.sum(q * g)) / w_sum
    return kl, dphi, dkl_dw[:, None] * dw


def separation(x: np.ndarray, side: np.ndarray, gap: float) -> tuple[float, np.ndarray]:
    """Cost of particle pairs across a cut closer than gap, and its gradient in x."""
    n_min = max(1, min(int(side.sum()), int((~side).sum())))
    g = np.zeros_like(x)
    if side.all() or not side.any():
        return 0.0, g
    a, b = np.where(side)[0], np.where(~side)[0]
    pairs = cKDTree(x[a]).query_ball_tree(cKDTree(x[b]), gap)
    cost = 0.0
    for ia, js in enumerate(pairs):
        if not js:
            continue
        i = a[ia]
        j = b[np.asarray(js)]
        diff = x[i] - x[j]
        d = np.maximum(np.linalg.norm(diff, axis=1), 1e-9)
        u = 1.0 - d / gap
        cost += float(np.sum(u * u))
        dd = (-2.0 * u / gap)[:, None] * diff / d[:, None]
        g[i] += dd.sum(0)
        np.add.at(g, j, -dd)
    return cost / n_min, g / n_min


def cut_sides(x: np.ndarray, c_a: np.ndarray, c_b: np.ndarray) -> np.ndarray:
    """Particles on piece a's side of the plane halfway between the pieces' centroids."""
    n = c_a - c_b
    return (x - 0.5 * (c_a + c_b)) @ n > 0


def rotation_error(R: np.ndarray, R_ref: np.ndarray) -> np.ndarray:
    from scipy.spatial.transform import Rotation

    return Rotation.from_matrix(R @ R_ref.T).as_rotvec()


def pose_distance(P: np.ndarray, P_ref: np.ndarray, length: float):
    """Per step k: |dp|^2 / l^2 + |theta|^2; and d/dp (K, 3), d/dtheta (K, 3) (world perturbations)."""
    dp = P[:, :3, 3] - P_ref[:, :3, 3]
    th = np.stack([rotation_error(P[k, :3, :3], P_ref[k, :3, :3]) for k in range(len(P))])
    d = np.sum(dp * dp, 1) / length ** 2 + np.sum(th * th, 1)
    return d, 2.0 * dp / length ** 2, 2.0 * th


def pose_grad_to_twists(g_p: np.ndarray, g_th: np.ndarray, P: np.ndarray, T: float) -> np.ndarray:
    """d/d twists (K, 6) of a loss with gradients g_p, g_th (K, 3) at the poses ending steps 0..K-1.

    The origin integrates v exactly (p_K = p_0 + T sum v_k); a world rotation dw in step k reaches
    the pose ending step K >= k as R_K R_{k+1}^T T dw (first order).
    """
    K = len(g_p)
    out = np.zeros((K, 6))
    out[:, :3] = T * np.cumsum(g_p[::-1], axis=0)[::-1]
    R = P[:, :3, :3]                                   # pose ending step k
    for k in range(K):
        for j in range(k, K):
            A = R[j] @ R[k].T
            out[k, 3:] += T * (A.T @ g_th[j])
    return out


def work(wrench: np.ndarray, twists: np.ndarray, T: float) -> tuple[np.ndarray, np.ndarray]:
    """Per step the work W_k the tools do on the material, and dW/d twist with the wrench held."""
    W = -T * np.sum(wrench * twists, axis=-1)
    return W, -T * wrench


def sdf_and_grad(collider, pos, quat, x: np.ndarray, h: float) -> tuple[np.ndarray, np.ndarray]:
    """Signed distance of world points to a collider (min over its shapes) and its gradient
    (central differences of step h)."""
    from psag.sim.kernels import eval_shape_sdf

    def f(p):
        return np.min([eval_shape_sdf(s, p.astype(np.float32), pos, quat) for s in collider.shapes], axis=0)

    phi = f(x).astype(np.float64)
    g = np.zeros_like(x, dtype=np.float64)
    for a in range(3):
        e = np.zeros(3)
        e[a] = h
        g[:, a] = (f(x + e).astype(np.float64) - f(x - e)) / (2 * h)
    return phi, g
