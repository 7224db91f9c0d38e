"""Helper stage `shapes`: generate the shape library and train the encoder on partial, noisy views.

Writes <out>/library.npz (points, categories, seeds), <out>/encoder.pt (weights and settings),
<out>/embeddings.npy (one mean embedding per library shape, from fresh views) and
<out>/summary.json (first and last loss, held-out category accuracy, per category the closest
Chamfer distance to a scene spec's object; the timings are facts of the cached record, returned in
the ItemResult). library.npz records the near-copy threshold, which the stages that use the library
check their objects against (psag.shapes.novelty).
Held-out accuracy is measured on views drawn with another seed than any training view.
"""
from __future__ import annotations

import json
import pathlib
import time

import numpy as np
import torch
from tqdm import tqdm

from psag.contracts import atomic_path, write_json
from psag.determinism import pin
from psag.shapes.config import ShapesConfig
from psag.stage import ItemResult
from psag.shapes.encoder import PointNet2Encoder
from psag.shapes.library import CATEGORIES, Shape, generate
from psag.shapes.novelty import closest, is_near_copy, spec_objects
from psag.shapes.views import canonical, partial_view, perceived_noise


def view_pool(shapes: list[Shape], views: int, rng, n: int) -> tuple[list[tuple[np.ndarray, np.ndarray]], np.ndarray]:
    """`views` partial views of every shape (noise-free, 2n points each, with their viewpoint) and the
    shape index of each."""
    pool, lab = [], []
    for i, s in enumerate(tqdm(shapes, desc="shapes: partial views", leave=False)):
        for _ in range(views):
            pool.append(partial_view(s.points, rng, 0.0, 2 * n, with_eye=True))
            lab.append(i)
    return pool, np.asarray(lab)


def jittered(pool: list[tuple[np.ndarray, np.ndarray]], rng, noise: float, n: int, depth_noise: float = 0.0,
             outlier_fraction: float = 0.0):
    """Canonical clouds of the pool's views, each resampled to n points with fresh Gaussian noise and, with
    depth_noise, perceived-depth noise along the viewing rays (psag.shapes.views.perceived_noise)."""
    xyz, ext = [], []
    for v, eye in pool:
        pts = v[rng.choice(len(v), n, replace=False)]
        pts = perceived_noise(pts, eye, rng, depth_noise, outlier_fraction) + rng.normal(scale=noise, size=(n, 3))
        c, e = canonical(pts)
        xyz.append(c), ext.append(e)
    return torch.from_numpy(np.stack(xyz)), torch.from_numpy(np.stack(ext))


def view_batch(shapes: list[Shape], views: int, rng, noise: float, n: int, depth_noise: float = 0.0,
               outlier_fraction: float = 0.0):
    pool, lab = view_pool(shapes, views, rng, n)
    xyz, ext = jittered(pool, rng, noise, n, depth_noise, outlier_fraction)
    return xyz, ext, lab


def embed_clouds(model: PointNet2Encoder, clouds: list[np.ndarray], n: int, seed: int = 0) -> np.ndarray:
    """Unit embeddings of observed clouds (any size, world frame): canonical frame, resampled to n."""
    rng = np.random.default_rng(seed)
    xyz, ext = zip(*(canonical(c[rng.choice(len(c), n, replace=len(c) < n)]) for c in clouds))
    with torch.no_grad():
        return model.embed(torch.from_numpy(np.stack(xyz)), torch.from_numpy(np.stack(ext))).numpy()


def train(cfg: ShapesConfig, spec_paths: dict, out_dir: pathlib.Path, progress: bool = True) -> ItemResult:
    """The library (no near-copy of an object of the scene specs `spec_paths`, name -> file) and its encoder."""
    e, lib = cfg.encoder, cfg.library
    pin(e.seed, e.threads)
    t0 = time.perf_counter()
    refs = spec_objects(spec_paths, lib.surface_points)
    shapes = generate(lib.per_category, lib.seed, lib.surface_points,
                      lambda s: is_near_copy(s, refs, lib.min_corpus_chamfer_m))
    gap = closest(np.stack([s.points for s in shapes]), [s.category for s in shapes], refs)
    t_lib = time.perf_counter() - t0
    cats = np.array([CATEGORIES.index(s.category) for s in shapes])
    model = PointNet2Encoder(e.embed_dim, len(CATEGORIES))
    opt = torch.optim.Adam(model.parameters(), lr=e.lr)
    sched = torch.optim.lr_scheduler.CosineAnnealingLR(opt, e.epochs)
    rng = np.random.default_rng([e.seed, 1])
    losses = []
    pool, idx = view_pool(shapes, e.views_per_shape, rng, e.points)
    bar = tqdm(range(e.epochs), desc="shapes: train encoder", disable=not progress)
    for _ in bar:
        xyz, ext = jittered(pool, rng, e.noise_m, e.points, e.depth_noise_m, e.outlier_fraction)
        y = torch.from_numpy(cats[idx])
        order = torch.randperm(len(y))
        total = 0.0
        for b in range(0, len(y), e.batch):
            sel = order[b:b + e.batch]
            _, logits = model(xyz[sel], ext[sel])
            loss = torch.nn.functional.cross_entropy(logits, y[sel])
            opt.zero_grad()
            loss.backward()
            opt.step()
            total += float(loss.detach()) * len(sel)
        sched.step()
        losses.append(total / len(y))
        bar.set_postfix(loss=f"{losses[-1]:.3f}")
    t_train = time.perf_counter() - t0 - t_lib
    model.eval()
    # library embeddings from fresh views; held-out accuracy from yet other views (nearest shape's category)
    ref_rng, test_rng = np.random.default_rng([e.seed, 2]), np.random.default_rng([e.seed, 3])
    with torch.no_grad():
        xyz, ext, idx = view_batch(shapes, 4, ref_rng, e.noise_m, e.points, e.depth_noise_m, e.outlier_fraction)
        z = model.embed(xyz, ext).numpy()
        emb = np.stack([z[idx == i].mean(0) for i in range(len(shapes))])
        emb /= np.linalg.norm(emb, axis=1, keepdims=True)
        xyz, ext, idx = view_batch(shapes, 2, test_rng, e.noise_m, e.points, e.depth_noise_m, e.outlier_fraction)
        zt = model.embed(xyz, ext).numpy()
    nearest = np.argmax(zt @ emb.T, axis=1)
    held_out = float(np.mean(cats[nearest] == cats[idx]))
    out_dir.mkdir(parents=True, exist_ok=True)
    paths = {k: out_dir / f for k, f in (("library", "library.npz"), ("encoder", "encoder.pt"),
                                          ("embeddings", "embeddings.npy"), ("summary", "summary.json"))}
    with atomic_path(paths["library"]) as tmp, open(tmp, "wb") as f:
        np.savez_compressed(f, points=np.stack([s.points for s in shapes]).astype(np.float32),
                            categories=np.array([s.category for s in shapes]), seeds=np.array([s.seed for s in shapes]),
                            sizes=np.array([json.dumps(s.size) for s in shapes]),
                            min_corpus_chamfer_m=np.float64(lib.min_corpus_chamfer_m))
    with atomic_path(paths["encoder"]) as tmp:
        torch.save({"state": model.state_dict(), "embed_dim": e.embed_dim, "points": e.points,
                    "categories": list(CATEGORIES)}, tmp)
    with atomic_path(paths["embeddings"]) as tmp, open(tmp, "wb") as f:
        np.save(f, emb.astype(np.float32))
    # the seconds go into the cached record (facts), not summary.json: a retrain writes the same bytes
    summary = {"shapes": len(shapes), "categories": len(CATEGORIES), "epochs": e.epochs, "loss_first": round(losses[0], 4),
               "loss_last": round(losses[-1], 4), "held_out_view_category_accuracy": round(held_out, 4),
               "closest_scene_chamfer_m": {c: round(gap[c], 5) if c in gap else None for c in CATEGORIES}}
    write_json(paths["summary"], summary)
    return ItemResult(paths, {"library_seconds": round(t_lib, 2), "train_seconds": round(t_train, 2)})


LIBRARY_FILES = ("library.npz", "encoder.pt", "embeddings.npy")   # what the graph stage loads


def load(shapes_dir: pathlib.Path):
    """(model, library points, categories, embeddings) of a trained helper stage output."""
    shapes_dir = pathlib.Path(shapes_dir)
    need = [shapes_dir / f for f in LIBRARY_FILES]
    missing = [str(p) for p in need if not p.exists()]
    if missing:
        raise FileNotFoundError(f"shape library not built ({', '.join(missing)} missing); run `psag run shapes`")
    lib = np.load(need[0])
    ck = torch.load(need[1], weights_only=True)
    model = PointNet2Encoder(ck["embed_dim"], len(ck["categories"]))
    model.load_state_dict(ck["state"])
    model.eval()
    return model, lib["points"].astype(float), [str(c) for c in lib["categories"]], np.load(need[2]), ck["points"]
