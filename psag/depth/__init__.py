"""Stage `depth`: Consistent Video Depth Estimation (Luo et al. 2020) as test-time optimization."""
from psag.depth.config import DepthConfig
from psag.depth.optimize import ConsistentDepth, Correspondences, consistent_depth, optimize

__all__ = ["DepthConfig", "ConsistentDepth", "Correspondences", "consistent_depth", "optimize"]
