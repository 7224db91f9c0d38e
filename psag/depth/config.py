"""DepthConfig: the `depth` section of params.yaml (Consistent Video Depth test-time optimization)."""
from __future__ import annotations

from dataclasses import dataclass, field


@dataclass(frozen=True)
class DepthConfig:
    gaps: tuple[int, ...] = (1, 2, 4, 8)  # frame pairs (i, i+g) for i a multiple of g, as Luo et al. sample them
    points_per_pair: int = 500            # static correspondences sampled per pair and iteration
    pool_per_pair: int = 20000            # correspondences kept per pair to sample from (random subset)
    iterations: int = 120
    lr: float = 0.02                      # Adam step of the depth correction
    pose_lr: float = 0.0005               # Adam step of the camera-pose twists (rad, m)
    field_cells: int = 2                  # the correction's smooth field: bilinear over (cells+1)^2 knots per frame
    w_reprojection: float = 1.0           # spatial loss: reprojection error / focal length
    w_disparity: float = 1.0              # disparity loss: |1/z_ij - 1/D_j| x median depth
    w_anchor: float = 10.0                # keeps the video's mean correction at zero (the network's metric scale)
    w_field: float = 0.01                 # keeps each frame's field small where the losses do not see it
    fb_threshold_px: float = 1.0          # flow-consistency mask
    dynamic_labels: tuple[str, ...] = ("hand",)   # always dynamic (the hand is the root of interaction)
    moving_px: float = 0.5                # a track whose median residual under the camera motion exceeds this moves
    ransac_px: float = 1.0                # PnP-RANSAC inlier threshold for the initial camera motion
    refine_poses: bool = False            # optimize the camera poses with the depth (Luo et al. keep them fixed)
    # `models` backend: the depth network itself is fine-tuned (Adam on its weights)
    network_iterations: int = 40
    network_lr: float = 1.0e-5
    pairs_per_step: int = 2
    seed: int = 0
    report_frames: int = 4

    def __post_init__(self) -> None:
        if not self.gaps or min(self.gaps) < 1:
            raise ValueError(f"gaps must be positive frame gaps, got {self.gaps}")
        if self.pool_per_pair < self.points_per_pair:
            raise ValueError("pool_per_pair must be >= points_per_pair")
        if self.points_per_pair < 16 or self.iterations < 0 or self.lr <= 0:
            raise ValueError("points_per_pair >= 16, iterations >= 0 and lr > 0 are required")
        if self.network_iterations < 0 or self.network_lr <= 0 or self.pairs_per_step < 1:
            raise ValueError("network_iterations >= 0, network_lr > 0 and pairs_per_step >= 1 are required")
        if self.field_cells < 0:
            raise ValueError("field_cells must be >= 0 (0 = no field, per-frame scale and shift only)")
        for name in ("w_reprojection", "w_disparity", "w_anchor", "w_field"):
            if getattr(self, name) < 0:
                raise ValueError(f"{name} must be >= 0")
