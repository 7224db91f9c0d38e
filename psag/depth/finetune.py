"""Consistent video depth with the `models` backend: fine-tune the depth network itself (ZoeDepth)
on the video's frame pairs, as Luo et al. do, instead of a correction of its output.

Each step takes a few sampled pairs, runs the network on their frames (with gradients), and
minimizes the same spatial and disparity losses over their static correspondences, jointly with the
camera poses; an anchor keeps the video's mean log-depth at the pretrained network's. The final
depth is the fine-tuned network's prediction for every frame.
"""
from __future__ import annotations

import numpy as np
import torch
from tqdm import tqdm

from psag.depth.camera import inverse_se3, pose_update
from psag.depth.config import DepthConfig
from psag.depth.losses import bilinear, correspondence_losses, gather
from psag.depth.result import ConsistentDepth, Correspondences


class NetworkDepth:
    """ZoeDepth from a local folder as a differentiable function frames -> (n, H, W) depth."""

    def __init__(self, weights_dir: str, device: str = "cpu"):
        from transformers import AutoImageProcessor, ZoeDepthForDepthEstimation

        from psag.perception.backends.models import weights_dirs
        d = weights_dirs(weights_dir)["zoedepth"]
        self.net = ZoeDepthForDepthEstimation.from_pretrained(d, local_files_only=True).to(device).eval()
        self.proc = AutoImageProcessor.from_pretrained(d, local_files_only=True)
        self.padded = bool(getattr(self.proc, "do_pad", False))
        self.device = device

    def __call__(self, frames) -> torch.Tensor:
        from psag.perception.backends.models import zoe_postprocess
        H, W = frames[0].shape[:2]
        x = self.proc(images=list(frames), return_tensors="pt")["pixel_values"].to(self.device)
        pred = self.net(pixel_values=x).predicted_depth
        return torch.stack([zoe_postprocess(p, (H, W), self.padded) for p in pred]).clamp_min(1e-3).double()


def finetune(rgb: np.ndarray, K: np.ndarray, W_init: np.ndarray, corr: list[Correspondences], cfg: DepthConfig,
             weights_dir: str, device: str = "cpu", progress: bool = True, desc: str = "fine-tune depth") -> ConsistentDepth:
    gen = torch.Generator().manual_seed(cfg.seed)
    net = NetworkDepth(weights_dir, device)
    T = len(rgb)
    Kt = torch.as_tensor(K, dtype=torch.float64)
    W0 = torch.as_tensor(W_init, dtype=torch.float64)
    xi = torch.zeros((T, 6), dtype=torch.float64, requires_grad=True)
    fixed = torch.ones((T, 1), dtype=torch.float64)
    fixed[0] = 0.0
    with torch.no_grad():
        initial = torch.cat([net(rgb[t:t + 1]) for t in range(T)])
    log_ref = torch.log(initial).mean(dim=(1, 2))
    depth_scale = float(initial.median())
    groups = [{"params": [p for p in net.net.parameters() if p.requires_grad], "lr": cfg.network_lr}]
    if cfg.refine_poses:
        groups.append({"params": [xi], "lr": cfg.pose_lr})
    opt = torch.optim.Adam(groups)
    corr = [c for c in corr if len(c.x)]
    history = []

    def pair_loss(c: Correspondences, maps: dict[int, torch.Tensor], sample: bool):
        n = len(c.x)
        pick = torch.randint(0, n, (cfg.points_per_pair,), generator=gen) if sample else torch.arange(n)
        x = torch.as_tensor(c.x, dtype=torch.float64)[pick]
        y = torch.as_tensor(c.y, dtype=torch.float64)[pick]
        zero = torch.zeros(len(pick), dtype=torch.long)
        z_i = gather(maps[c.i][None], zero, x)
        d_j = bilinear(maps[c.j][None], zero, y)
        W = W0 @ pose_update(xi * fixed)
        M = (inverse_se3(W[c.j]) @ W[c.i]).expand(len(pick), 4, 4)
        s, d = correspondence_losses(z_i, d_j, M, Kt, x, y, depth_scale)
        return s.mean(), d.mean()

    def evaluate_all():
        with torch.no_grad():
            maps = {t: initial_or_net(t) for t in range(T)}
            vals = [pair_loss(c, maps, False) for c in corr]
        s = float(np.mean([v[0] for v in vals])) if vals else 0.0
        d = float(np.mean([v[1] for v in vals])) if vals else 0.0
        return {"total": cfg.w_reprojection * s + cfg.w_disparity * d, "spatial": s, "disparity": d}

    def initial_or_net(t):
        return net(rgb[t:t + 1])[0]

    if corr:
        history.append({"iteration": 0, **evaluate_all()})
        for _ in tqdm(range(cfg.network_iterations), desc=desc, disable=not progress, leave=False):
            batch = [corr[k] for k in torch.randint(0, len(corr), (cfg.pairs_per_step,), generator=gen).tolist()]
            frames = sorted({f for c in batch for f in (c.i, c.j)})
            pred = net(rgb[frames])
            maps = dict(zip(frames, pred))
            losses = [pair_loss(c, maps, True) for c in batch]
            s = torch.stack([v[0] for v in losses]).mean()
            d = torch.stack([v[1] for v in losses]).mean()
            anchor = ((torch.log(pred).mean(dim=(1, 2)) - log_ref[frames]).mean()) ** 2
            total = cfg.w_reprojection * s + cfg.w_disparity * d + cfg.w_anchor * anchor
            opt.zero_grad()
            total.backward()
            opt.step()
        history.append({"iteration": cfg.network_iterations, **evaluate_all()})
    with torch.no_grad():
        depth = torch.cat([net(rgb[t:t + 1]) for t in range(T)]).numpy().astype(np.float32)
        W = (W0 @ pose_update(xi * fixed)).numpy()
    return ConsistentDepth(depth=depth, world_from_camera=W, log_scale=np.zeros(T), shift_m=np.zeros(T),
                           losses=history, pairs=len(corr), correspondences=int(sum(len(c.x) for c in corr)))
