"""Test-time optimization of consistent video depth over sampled frame pairs (torch, CPU).

The depth correction (psag.depth.correction) and the camera poses (frame 0 fixed: it defines the
world) are optimized with Adam to minimize the spatial and disparity losses over the pairs' static
correspondences, plus an anchor that keeps the video's mean correction at zero. Dynamic objects
never enter the losses; their depth is corrected by their frame's scale, shift and field only.
"""
from __future__ import annotations

import numpy as np
import torch
from tqdm import tqdm

from psag.depth.camera import inverse_se3, pose_update
from psag.depth.config import DepthConfig
from psag.depth.correction import DepthCorrection
from psag.depth.losses import bilinear, correspondence_losses, gather
from psag.depth.pairs import pair_flows, sample_pairs, static_correspondences
from psag.depth.poses import keyframe_poses, moving_tracks
from psag.depth.result import ConsistentDepth, Correspondences


EVAL_POINTS = 2000          # correspondences per pair behind the reported first/last losses


def objective(model: DepthCorrection, raw: torch.Tensor, W: torch.Tensor, K: torch.Tensor, batch, depth_scale: float):
    """Mean spatial and disparity losses of a batch (pair index per point, the pairs' frames i and j,
    pixels x of frame i, pixels y of frame j)."""
    pair, pi, pj, x, y = batch
    i, j = pi[pair], pj[pair]
    shape = tuple(raw.shape[1:])
    z_i = model.at(gather(raw, i, x), i, x, shape)
    d_j = model.at(bilinear(raw, j, y), j, y, shape)
    M = (inverse_se3(W[pj]) @ W[pi])[pair]                      # cam_j <- cam_i, one product per pair
    spatial, disparity = correspondence_losses(z_i, d_j, M, K, x, y, depth_scale)
    return spatial.mean(), disparity.mean()


def optimize(raw: np.ndarray, K: np.ndarray, W_init: np.ndarray, corr: list[Correspondences], cfg: DepthConfig,
             progress: bool = True, desc: str = "consistent depth") -> ConsistentDepth:
    T, H, Wd = raw.shape
    gen = torch.Generator().manual_seed(cfg.seed)
    raw_t = torch.as_tensor(raw, dtype=torch.float64)
    Kt = torch.as_tensor(K, dtype=torch.float64)
    W0 = torch.as_tensor(W_init, dtype=torch.float64)
    depth_scale = float(np.median(raw))
    model = DepthCorrection(T, cfg.field_cells, depth_scale)
    xi = torch.zeros((T, 6), dtype=torch.float64, requires_grad=True)
    fixed = torch.ones((T, 1), dtype=torch.float64)
    fixed[0] = 0.0
    groups = [{"params": list(model.parameters()), "lr": cfg.lr}]
    if cfg.refine_poses:
        groups.append({"params": [xi], "lr": cfg.pose_lr})
    opt = torch.optim.Adam(groups)
    corr = [c for c in corr if len(c.x)]
    sizes = torch.tensor([len(c.x) for c in corr])
    offsets = torch.cumsum(torch.cat([torch.zeros(1, dtype=torch.long), sizes[:-1]]), 0)
    pair_i = torch.tensor([c.i for c in corr], dtype=torch.long)
    pair_j = torch.tensor([c.j for c in corr], dtype=torch.long)
    all_p = torch.cat([torch.full((len(c.x),), k) for k, c in enumerate(corr)]) if corr else torch.zeros(0, dtype=torch.long)
    all_x = torch.as_tensor(np.concatenate([c.x for c in corr]) if corr else np.zeros((0, 2)), dtype=torch.float64)
    all_y = torch.as_tensor(np.concatenate([c.y for c in corr]) if corr else np.zeros((0, 2)), dtype=torch.float64)
    history = []

    def poses():
        return W0 @ pose_update(xi * fixed)

    def step_losses(sample: bool):
        if sample:
            pick = (offsets[:, None] + (torch.rand((len(corr), cfg.points_per_pair), generator=gen)
                                        * sizes[:, None]).long()).reshape(-1)
        else:   # the reported losses: a fixed subset of every pair (pools are in random order)
            pick = torch.cat([o + torch.arange(min(int(n), EVAL_POINTS)) for o, n in zip(offsets, sizes)])
        batch = (all_p[pick], pair_i, pair_j, all_x[pick], all_y[pick])
        spatial, disparity = objective(model, raw_t, poses(), Kt, batch, depth_scale)
        total = (cfg.w_reprojection * spatial + cfg.w_disparity * disparity
                 + cfg.w_anchor * model.anchor() + cfg.w_field * model.field_energy())
        return total, spatial, disparity

    if corr:
        with torch.no_grad():
            total, s, d = step_losses(False)
        history.append({"iteration": 0, "total": float(total), "spatial": float(s), "disparity": float(d)})
        for _ in tqdm(range(cfg.iterations), desc=desc, disable=not progress, leave=False):
            opt.zero_grad()
            total, s, d = step_losses(True)
            total.backward()
            opt.step()
        with torch.no_grad():
            total, s, d = step_losses(False)
        history.append({"iteration": cfg.iterations, "total": float(total), "spatial": float(s), "disparity": float(d)})
    with torch.no_grad():
        depth = model(raw_t).numpy().astype(np.float32)
        W = poses().numpy()
    return ConsistentDepth(depth=depth, world_from_camera=W, log_scale=model.log_scale.detach().numpy().copy(),
                           shift_m=(model.shift.detach() * depth_scale).numpy().copy(), losses=history,
                           pairs=len(corr), correspondences=int(sizes.sum()) if corr else 0)


def consistent_depth(raw: np.ndarray, K: np.ndarray, rgb: np.ndarray, flow_fwd: np.ndarray, flow_bwd: np.ndarray,
                     instance: np.ndarray, labels: dict[int, str], cfg: DepthConfig, progress: bool = True,
                     desc: str = "consistent depth", network: str | None = None) -> ConsistentDepth:
    """The whole method on one video: pairs, flows, static background, initial poses, optimization.

    With `network` (a weights folder of the models backend) the depth network is fine-tuned;
    otherwise the per-video depth correction is optimized.
    """
    T = raw.shape[0]
    pfs = pair_flows(sample_pairs(T, cfg.gaps), rgb, flow_fwd, flow_bwd, cfg.fb_threshold_px)
    consecutive = sorted((pf for pf in pfs if pf.j == pf.i + 1), key=lambda pf: pf.i)
    W_init = keyframe_poses(raw, K, rgb, instance, labels, cfg.dynamic_labels, cfg.ransac_px)
    moving = moving_tracks(raw, K, W_init, consecutive, instance, labels, cfg.dynamic_labels, cfg.moving_px)
    corr = []
    rng = np.random.default_rng(cfg.seed)
    for pf in pfs:
        dynamic = set().union(*moving[pf.i:pf.j]) if moving else set()
        x, y = static_correspondences(pf, instance, dynamic)
        keep = rng.permutation(len(x))[: cfg.pool_per_pair]     # random order, bounded memory
        corr.append(Correspondences(pf.i, pf.j, x[keep], y[keep]))
    if network is not None:
        from psag.depth.finetune import finetune
        out = finetune(rgb, K, W_init, corr, cfg, network, progress=progress, desc=desc)
    else:
        out = optimize(raw, K, W_init, corr, cfg, progress, desc)
    out.moving = [sorted(m) for m in moving]
    return out
