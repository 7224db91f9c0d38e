"""Report picture of the vision stage: held-out scenes with rendered and predicted depth and instances."""
from __future__ import annotations

import pathlib

import numpy as np

from psag.contracts import atomic_path
from psag.vision.nets import CATEGORIES


def _ids_rgb(ids: np.ndarray) -> np.ndarray:
    lut = np.random.default_rng(7).integers(40, 255, size=(int(ids.max()) + 1, 3)).astype(np.uint8)
    lut[0] = 0
    return lut[ids]


def validation_figure(samples, preds, models, path: pathlib.Path) -> pathlib.Path:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from psag.vision.infer import instances

    cols = ("image", "depth (rendered)", "depth (predicted)", "instances (rendered)", "instances (predicted)")
    fig, axes = plt.subplots(len(samples), len(cols), figsize=(2.6 * len(cols), 2.0 * len(samples)), squeeze=False)
    for r, (s, p) in enumerate(zip(samples, preds)):
        top = float(np.percentile(s.depth[s.depth > 0], 98))
        pred_ids = np.zeros(s.instance.shape, np.int32)
        names = []
        for k, (c, _, m) in enumerate(instances(p, range(1, len(CATEGORIES)), models.group), start=1):
            pred_ids[m] = k
            names.append(CATEGORIES[c])
        rel = np.abs(p.depth - s.depth)[s.depth > 0].mean() / s.depth[s.depth > 0].mean()
        for c, (img, title) in enumerate(((s.rgb, f"seed {s.seed}"), (s.depth, ""), (p.depth, f"rel. err {rel:.3f}"),
                                          (_ids_rgb(s.instance), ""), (_ids_rgb(pred_ids), ", ".join(names[:4])))):
            ax = axes[r, c]
            ax.imshow(img, cmap="viridis", vmin=0, vmax=top) if img.ndim == 2 else ax.imshow(img)
            ax.set_xticks([]), ax.set_yticks([])
            ax.set_title(title, fontsize=6)
            if r == 0:
                ax.set_xlabel(cols[c], fontsize=7)
                ax.xaxis.set_label_position("top")
    fig.tight_layout()
    path = pathlib.Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    with atomic_path(path) as tmp:
        fig.savefig(tmp, format="png", dpi=80)
    plt.close(fig)
    return path
