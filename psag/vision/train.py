"""Helper stage `vision`: render the randomised training set and train the two networks on the CPU.

Writes <out>/depth.pt and <out>/seg.pt (weights and settings) and <out>/summary.json (losses per
epoch, validation figures on held-out scenes, the seeds refused as corpus copies); the timings
are facts of the cached record, returned in the ItemResult. Validation scenes are drawn from
seeds no training scene uses.
"""
from __future__ import annotations

import pathlib
import time

import numpy as np
import torch

from psag.contracts import atomic_path, write_json
from psag.determinism import pin
from psag.stage import ItemResult
from psag.vision import metrics
from psag.vision.config import VisionConfig
from psag.vision.dataset import Sample, build_set
from psag.vision.fit import fit, targets
from psag.vision.infer import Models, Prediction, instances
from psag.vision.nets import CATEGORIES

VAL_SEED_OFFSET = 1_000_000      # validation layouts: seeds this far above the training ones


def predict_samples(models: Models, samples: list[Sample]) -> list[Prediction]:
    """Predictions at the samples' own (working) size."""
    from psag.vision.infer import predict
    return [predict(models, [s.rgb], s.K)[0] for s in samples]


def validate(models: Models, samples: list[Sample]) -> tuple[dict, list[Prediction]]:
    preds = predict_samples(models, samples)
    rel, d1, ious, missed, spurious, n_gt, agree, matched, acc = [], [], [], 0, 0, 0, 0, 0, []
    wanted = range(1, len(CATEGORIES))
    for s, p in zip(samples, preds):
        a, b = metrics.depth_errors(p.depth, s.depth)
        rel.append(a), d1.append(b)
        acc.append(float((p.prob.argmax(0) == s.category).mean()))
        H, W = s.depth.shape
        inst = instances(p, wanted, models.group)
        sc = metrics.instance_scores(inst, s.instance, s.category, max(4, int(models.group.min_area_frac * H * W)))
        ious += sc["ious"]
        missed, spurious, n_gt = missed + sc["missed"], spurious + sc["spurious"], n_gt + sc["gt"]
        agree, matched = agree + sc["class_agree"], matched + sc["matched"]
    return {"images": len(samples), "depth_abs_rel": round(float(np.mean(rel)), 4),
            "depth_delta1": round(float(np.mean(d1)), 4), "semantic_pixel_accuracy": round(float(np.mean(acc)), 4),
            "mask_iou": round(float(np.mean(ious)), 4) if ious else None, "instances": n_gt,
            "missed": missed, "spurious": spurious,
            "matched_class_accuracy": round(agree / matched, 4) if matched else None}, preds


def references(spec_paths: dict[str, pathlib.Path]):
    """The corpus scene specs a training scene must not copy, by name."""
    from psag.corpus.scene import load_spec
    return {name: load_spec(str(p)) for name, p in sorted(spec_paths.items())}


def train(cfg: VisionConfig, spec_paths: dict[str, pathlib.Path], out_dir: pathlib.Path,
          reports: pathlib.Path | None = None, progress: bool = True) -> ItemResult:
    t = cfg.train
    pin(t.seed, t.threads)
    t0, c0 = time.perf_counter(), time.process_time()   # wall and CPU time (the machine may be shared)
    refs = references(spec_paths)
    d = cfg.dataset
    train_set, refused = build_set(range(d.seed, d.seed + d.scenes), d, refs, "vision: render training set", progress)
    val_seed = d.seed + VAL_SEED_OFFSET
    val_set, refused_val = build_set(range(val_seed, val_seed + d.val_scenes), d, refs, "vision: render validation set",
                                     progress)
    t_render, c_render = time.perf_counter() - t0, time.process_time() - c0
    depth_net, seg_net, history = fit(cfg, targets(train_set, float(d.width)), progress)
    t_train, c_train = time.perf_counter() - t0 - t_render, time.process_time() - c0 - c_render
    models = Models(depth_net, seg_net, d.width, cfg.group)
    val, preds = validate(models, val_set)
    out_dir.mkdir(parents=True, exist_ok=True)
    paths = {"depth": out_dir / "depth.pt", "seg": out_dir / "seg.pt", "summary": out_dir / "summary.json"}
    from psag.config import to_plain
    with atomic_path(paths["depth"]) as tmp:
        torch.save({"state": depth_net.state_dict(), "channels": list(cfg.nets.depth_channels), "width": d.width}, tmp)
    with atomic_path(paths["seg"]) as tmp:
        torch.save({"state": seg_net.state_dict(), "channels": list(cfg.nets.seg_channels),
                    "categories": list(CATEGORIES), "group": to_plain(cfg.group)}, tmp)
    n_params = {k: sum(p.numel() for p in m.parameters()) for k, m in (("depth", depth_net), ("seg", seg_net))}
    summary = {"train_images": len(train_set), "val_images": len(val_set), "size": [d.width, d.height],
               "parameters": n_params, "epochs": t.epochs, "loss_first": history[0], "loss_last": history[-1],
               "validation": val, "refused_corpus_copies": refused + refused_val}
    write_json(paths["summary"], summary)
    if reports is not None:
        from psag.vision.figures import validation_figure
        paths["figure"] = validation_figure(val_set[:6], preds[:6], models, reports / "validation.png")
    return ItemResult(paths, {"render_seconds": round(t_render, 2), "train_seconds": round(t_train, 2),
                              "render_cpu_seconds": round(c_render, 2), "train_cpu_seconds": round(c_train, 2),
                              "threads": t.threads})
