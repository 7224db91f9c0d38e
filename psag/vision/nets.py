"""The two small U-Nets: metric depth, and semantic classes with instance-centre offsets.

Both take an RGB image at the working size and see it through a stride-2 stem, a U-Net of a few
levels, and a 1x1 head upsampled to the input size. Depth is predicted as log-depth of a canonical
camera whose focal length is the working width (F0 = width px): the metric depth of a camera of
focal f (at the working size) is exp(out) * f / F0, so the scale comes from the intrinsics and
the same network serves any focal length (trained over a range of fields of view).
The segmentation head gives one logit per category of the closed vocabulary (0 = background:
the room) and two channels of the offset from each pixel to its instance's centre, in units of
OFFSET_SCALE working pixels.
"""
from __future__ import annotations

import torch
import torch.nn as nn
import torch.nn.functional as F

# the closed vocabulary: the corpus's object kinds (psag.corpus.objects.KINDS, a test checks) and the
# hand; written out so that the networks load without the corpus's geometry libraries
CATEGORIES: tuple[str, ...] = ("background", "table", "board", "knife", "carton", "cup", "rolling_pin", "slicer",
                               "cucumber", "tomato", "banana", "avocado", "pit", "dough", "pizza", "liquid",
                               "apple", "mug", "bottle", "hand")
OFFSET_SCALE = 16.0


def _block(cin: int, cout: int) -> nn.Sequential:
    return nn.Sequential(nn.Conv2d(cin, cout, 3, padding=1, bias=False), nn.BatchNorm2d(cout), nn.ReLU(inplace=True),
                         nn.Conv2d(cout, cout, 3, padding=1, bias=False), nn.BatchNorm2d(cout), nn.ReLU(inplace=True))


class UNet(nn.Module):
    def __init__(self, out_channels: int, channels=(16, 32, 64, 96), in_channels: int = 3):
        super().__init__()
        c0 = channels[0]
        self.stem = nn.Sequential(nn.Conv2d(in_channels, c0, 3, stride=2, padding=1, bias=False),
                                  nn.BatchNorm2d(c0), nn.ReLU(inplace=True))
        self.down = nn.ModuleList()
        c = c0
        for k in channels:
            self.down.append(_block(c, k))
            c = k
        self.up = nn.ModuleList()
        for k in reversed(channels[:-1]):
            self.up.append(_block(c + k, k))
            c = k
        self.head = nn.Conv2d(c, out_channels, 1)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        size = x.shape[-2:]
        x = self.stem(x)
        skips = []
        for i, block in enumerate(self.down):
            x = block(x)
            if i < len(self.down) - 1:
                skips.append(x)
                x = F.max_pool2d(x, 2)
        for block in self.up:
            s = skips.pop()
            x = block(torch.cat([F.interpolate(x, size=s.shape[-2:], mode="bilinear", align_corners=False), s], 1))
        return F.interpolate(self.head(x), size=size, mode="bilinear", align_corners=False)


def normalise(rgb_uint8: torch.Tensor) -> torch.Tensor:
    """(B, H, W, 3) uint8 -> (B, 3, H, W) float, roughly zero mean and unit spread."""
    return (rgb_uint8.permute(0, 3, 1, 2).float() / 255.0 - 0.5) / 0.25


class DepthNet(nn.Module):
    def __init__(self, channels=(16, 32, 64, 96), width: int = 160):
        super().__init__()
        self.net = UNet(1, channels)
        self.f0 = float(width)                 # the canonical focal length (px at the working size)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        """Canonical log-depth (B, H, W)."""
        return self.net(x)[:, 0]

    def metric(self, log_canonical: torch.Tensor, focal_px) -> torch.Tensor:
        """Metric depth (m) of a camera with this focal length at the working size."""
        f = torch.as_tensor(focal_px, dtype=log_canonical.dtype).reshape(-1, 1, 1)
        return torch.exp(log_canonical) * f / self.f0


class SegNet(nn.Module):
    def __init__(self, channels=(16, 32, 64, 96)):
        super().__init__()
        self.net = UNet(len(CATEGORIES) + 2, channels)

    def forward(self, x: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """Class logits (B, C, H, W) and centre offsets (B, 2, H, W) in OFFSET_SCALE px."""
        y = self.net(x)
        return y[:, :len(CATEGORIES)], y[:, len(CATEGORIES):]
