"""Same inputs, same bytes: pin what draws random numbers or reorders floating-point sums.

Each stage calls `pin()` before its per-item work. What it pins, and why:
- open3d runs its reductions (the normal equations of ICP, say) on oneAPI TBB threads; how the
  sum is split changed the last bits from run to run (5 distinct ICP poses in 20 identical calls
  here), and those bits then moved a whole graph node. One thread fixes the order on any machine.
- torch: a seed, deterministic algorithms, a fixed number of intra-op threads (a reduction split
  over another number of threads sums in another order, so the count is part of the result).
- OpenCV: a fixed thread count and a seeded RNG for anything that draws from cv::theRNG().
Python's string hash seed, which orders sets, differs per process and cannot be pinned from inside
it: code must sort a set before choosing from it (psag/graph/subtasks.py did not).
"""
from __future__ import annotations

THREADS = 1  # also the right count on the shared 2-core machines (more threads only contend)


def pin(seed: int = 0, threads: int = THREADS) -> None:
    """Pin the libraries this process uses (those not imported yet are imported here)."""
    import cv2
    import open3d as o3d
    import torch

    o3d.utility.set_max_threads(threads)
    torch.manual_seed(seed)
    torch.use_deterministic_algorithms(True)
    if torch.get_num_threads() != threads:
        torch.set_num_threads(threads)
    cv2.setNumThreads(threads)
    cv2.setRNGSeed(seed)

