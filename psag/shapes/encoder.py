"""A PointNet++-style encoder (single-scale grouping) in torch: two set-abstraction levels and a global one.

Set abstraction: farthest point sampling picks centroids, each centroid groups its k nearest
points, a shared MLP on (relative xyz, features) and a max-pool give the centroid's feature
(Qi et al. 2017). The global feature, with the cloud's log extents (scale matters: a cup is not a
mug), goes to a unit-norm embedding used for retrieval and to a category head used for training.
"""
from __future__ import annotations

import torch
from torch import nn


def farthest_point_sample(xyz: torch.Tensor, m: int) -> torch.Tensor:
    """(B, m) indices of m farthest-point-sampled points of xyz (B, N, 3), starting at point 0."""
    B, N, _ = xyz.shape
    idx = torch.zeros(B, m, dtype=torch.long)
    dist = torch.full((B, N), float("inf"))
    far = torch.zeros(B, dtype=torch.long)
    ar = torch.arange(B)
    for i in range(m):
        idx[:, i] = far
        d = ((xyz - xyz[ar, far][:, None]) ** 2).sum(-1)
        dist = torch.minimum(dist, d)
        far = dist.argmax(-1)
    return idx


def _gather(x: torch.Tensor, idx: torch.Tensor) -> torch.Tensor:
    """x (B, N, C) at idx (B, ...) -> (B, ..., C)."""
    B = x.shape[0]
    flat = idx.reshape(B, -1)
    out = torch.gather(x, 1, flat[..., None].expand(-1, -1, x.shape[-1]))
    return out.reshape(*idx.shape, x.shape[-1])


def _mlp(sizes) -> nn.Sequential:
    layers = []
    for a, b in zip(sizes[:-1], sizes[1:]):
        layers += [nn.Linear(a, b), nn.ReLU()]
    return nn.Sequential(*layers)


class SetAbstraction(nn.Module):
    def __init__(self, n_centroids: int, k: int, in_features: int, widths):
        super().__init__()
        self.m, self.k = n_centroids, k
        self.mlp = _mlp([3 + in_features, *widths])

    def forward(self, xyz: torch.Tensor, feats: torch.Tensor | None):
        with torch.no_grad():
            centre_idx = farthest_point_sample(xyz, self.m)
            centres = _gather(xyz, centre_idx)                               # (B, m, 3)
            d = torch.cdist(centres, xyz)                                    # (B, m, N)
            nbr = d.topk(min(self.k, xyz.shape[1]), largest=False).indices   # (B, m, k)
        rel = _gather(xyz, nbr) - centres[:, :, None]                        # (B, m, k, 3)
        x = rel if feats is None else torch.cat([rel, _gather(feats, nbr)], -1)
        return centres, self.mlp(x).max(2).values                            # (B, m, C)


class PointNet2Encoder(nn.Module):
    def __init__(self, embed_dim: int, n_classes: int):
        super().__init__()
        self.sa1 = SetAbstraction(32, 16, 0, (32, 64))
        self.sa2 = SetAbstraction(8, 8, 64, (96, 128))
        self.glob = _mlp([3 + 128, 128])
        self.head = nn.Sequential(nn.Linear(128 + 3, 128), nn.ReLU(), nn.Linear(128, embed_dim))
        self.classify = nn.Linear(embed_dim, n_classes)

    def embed(self, xyz: torch.Tensor, log_extents: torch.Tensor) -> torch.Tensor:
        """Unit-norm embeddings (B, D) of canonical clouds (B, N, 3) with their log extents (B, 3)."""
        c1, f1 = self.sa1(xyz, None)
        c2, f2 = self.sa2(c1, f1)
        g = self.glob(torch.cat([c2, f2], -1)).max(1).values
        z = self.head(torch.cat([g, (log_extents + 1.5) * 2.0], -1))
        return nn.functional.normalize(z, dim=-1)

    def forward(self, xyz, log_extents):
        z = self.embed(xyz, log_extents)
        return z, self.classify(z * 10.0)
