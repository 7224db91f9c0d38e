"""Stage `perceive`: per frame metric depth, prompted detection, instance masks, DIS flow, tracks.

Backends (registry in psag.perception.backends, chosen by `perceive.backend`): `oracle` (the corpus's
ground truth through an error model: an upper bound that needs ground truth) and `models` (ZoeDepth,
Grounding DINO, SAM from local weights). Every backend sees the video's frames, its calibration's
intrinsics and its prompt's categories; only the oracle reads ground truth.
The stage is psag.perception.stage; other stages read its output through psag.perception.reader.
Nothing heavy is imported here, so a reader of percept.zarr does not depend on the backends' code.
"""
