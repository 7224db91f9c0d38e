"""Stage `depth`: Consistent Video Depth Estimation (Luo et al. 2020) as test-time optimization.

The stage is psag.depth.stage; the optimization psag.depth.optimize; other stages read its output
through psag.depth.reader. Nothing heavy is imported here, so a reader of depth.zarr does not
depend on the optimizer's code.
"""
