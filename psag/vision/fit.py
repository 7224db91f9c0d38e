"""Training of the two networks on rendered samples: targets, augmentation, losses, the loop.

Pure torch and numpy (no rendering), so it runs wherever torch does. Depth is learnt as the
canonical log-depth (psag.vision.nets), classes by cross-entropy weighted by 1/sqrt(pixel
frequency) (thin tools and hands count), offsets by L1 on the instances' pixels.
"""
from __future__ import annotations

import numpy as np
import torch
import torch.nn.functional as F
from tqdm import tqdm

from psag.vision.config import VisionConfig
from psag.vision.nets import CATEGORIES, OFFSET_SCALE, DepthNet, SegNet, normalise


def targets(samples, f0: float) -> dict[str, torch.Tensor]:
    """Network inputs and targets: canonical log-depth, classes, centre offsets (OFFSET_SCALE px)."""
    rgb = np.stack([s.rgb for s in samples])
    depth = np.stack([s.depth for s in samples])
    valid = depth > 0
    focal = np.array([s.K[0, 0] for s in samples])
    logz = np.where(valid, np.log(np.maximum(depth, 1e-6) * f0 / focal[:, None, None]), 0.0)
    N, H, W = depth.shape
    ys, xs = np.mgrid[0:H, 0:W]
    off = np.zeros((N, 2, H, W), np.float32)
    for n, s in enumerate(samples):
        ids = s.instance.ravel()
        cnt = np.bincount(ids)
        cx = np.bincount(ids, xs.ravel()) / np.maximum(cnt, 1)
        cy = np.bincount(ids, ys.ravel()) / np.maximum(cnt, 1)
        off[n, 0] = (cx[s.instance] - xs) / OFFSET_SCALE
        off[n, 1] = (cy[s.instance] - ys) / OFFSET_SCALE
    fg = np.stack([s.instance > 0 for s in samples])
    return {"rgb": torch.from_numpy(rgb), "logz": torch.from_numpy(logz.astype(np.float32)),
            "valid": torch.from_numpy(valid), "cat": torch.from_numpy(np.stack([s.category for s in samples])),
            "off": torch.from_numpy(off), "fg": torch.from_numpy(fg)}


def class_weights(cat: torch.Tensor) -> torch.Tensor:
    """1/sqrt(pixel frequency), mean 1 over the classes present: thin tools and hands count."""
    freq = torch.bincount(cat.reshape(-1), minlength=len(CATEGORIES)).double()
    w = torch.where(freq > 0, 1.0 / torch.sqrt(freq.clamp(min=1)), torch.zeros_like(freq))
    return (w / w[freq > 0].mean()).float()


def _augment(b: dict, gen: torch.Generator) -> tuple[torch.Tensor, dict]:
    """Normalised images with brightness and contrast jitter; the batch mirrored half the time."""
    x = normalise(b["rgb"])
    B = len(x)
    a = 1 + 0.3 * (torch.rand(B, 1, 1, 1, generator=gen) - 0.5)
    c = 0.3 * (torch.rand(B, 1, 1, 1, generator=gen) - 0.5)
    x = x * a.to(x.device) + c.to(x.device)
    if torch.rand(1, generator=gen).item() < 0.5:
        x = x.flip(-1)
        b = {k: v.flip(-1) for k, v in b.items() if k != "rgb"}
        b["off"] = b["off"] * torch.tensor([-1.0, 1.0], device=x.device).reshape(1, 2, 1, 1)
    return x, b


def losses(depth_net: DepthNet, seg_net: SegNet, x: torch.Tensor, b: dict, weights: torch.Tensor,
           offset_weight: float) -> tuple[torch.Tensor, torch.Tensor]:
    pred = depth_net(x)
    v = b["valid"]
    l_depth = (pred - b["logz"]).abs()[v].mean()
    logits, off = seg_net(x)
    l_seg = F.cross_entropy(logits, b["cat"], weight=weights)
    fg = b["fg"]
    l_off = (off - b["off"]).abs().sum(1)[fg].mean() if fg.any() else off.sum() * 0
    return l_depth, l_seg + offset_weight * l_off


def fit(cfg: VisionConfig, data: dict, progress: bool = True, device: str = "cpu") -> tuple[DepthNet, SegNet, list[dict]]:
    """Both networks trained on `data` (targets()); `device` other than the CPU for experiments only."""
    t = cfg.train
    depth_net = DepthNet(cfg.nets.depth_channels, cfg.dataset.width).to(device)
    seg_net = SegNet(cfg.nets.seg_channels).to(device)
    params = list(depth_net.parameters()) + list(seg_net.parameters())
    opt = torch.optim.AdamW(params, lr=t.lr, weight_decay=1e-4)
    N = len(data["rgb"])
    steps = t.epochs * max(1, (N + t.batch - 1) // t.batch)
    sched = torch.optim.lr_scheduler.OneCycleLR(opt, max_lr=t.lr, total_steps=steps, pct_start=0.15)
    weights = class_weights(data["cat"]).to(device)
    gen = torch.Generator().manual_seed(t.seed)
    history = []
    bar = tqdm(range(t.epochs), desc="vision: train", disable=not progress)
    for _ in bar:
        depth_net.train(), seg_net.train()
        order = torch.randperm(N, generator=gen)
        tot_d = tot_s = 0.0
        for i in range(0, N, t.batch):
            sel = order[i:i + t.batch]
            x, b = _augment({k: v[sel].to(device) for k, v in data.items()}, gen)
            ld, ls = losses(depth_net, seg_net, x, b, weights, t.offset_weight)
            opt.zero_grad()
            (ld + ls).backward()
            opt.step()
            sched.step()
            tot_d += float(ld.detach()) * len(sel)
            tot_s += float(ls.detach()) * len(sel)
        history.append({"depth_log_l1": round(tot_d / N, 4), "seg": round(tot_s / N, 4)})
        bar.set_postfix(**history[-1])
    return depth_net.cpu().eval(), seg_net.cpu().eval(), history
