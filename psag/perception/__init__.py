"""Stage `perceive`: per frame metric depth, prompted detection, instance masks, DIS flow, tracks.

Backends (registry in psag.perception.backends, chosen by `perceive.backend`): `synthetic` (corpus
ground truth through an error model) and `models` (ZoeDepth, Grounding DINO, SAM from local weights).
The stage is psag.perception.stage; other stages read its output through psag.perception.reader.
Nothing heavy is imported here, so a reader of percept.zarr does not depend on the backends' code.
"""
