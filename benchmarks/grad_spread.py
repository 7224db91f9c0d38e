"""How far apart two runs' twist gradients are on one device (benchmarks/mpm.py's scene and loss):
hand vs hand, warp vs warp (on CUDA the atomic sums add in another order each run) and hand vs
warp, each as max |difference| / max |gradient|. The yardstick for mpm.py's hand-vs-warp figure.

    python benchmarks/grad_spread.py --device cuda:0 --sizes 96,128 --substeps 1000
"""
import argparse
import json
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
import mpm  # noqa: E402


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--device", default="cpu")
    ap.add_argument("--sizes", default="twin,48")
    ap.add_argument("--substeps", type=int, default=1000)
    ap.add_argument("--json", default=None)
    a = ap.parse_args()
    out = []
    for size in a.sizes.split(","):
        scene = mpm.make_scene(mpm.SIZES[size])
        T = max(1, a.substeps // mpm.SUBSTEPS)
        g = {k: [mpm._fwd_bwd(scene, a.device, T, adjoints=k)[5] for _ in range(2)] for k in ("hand", "warp")}
        scale = float(np.abs(g["warp"][0]).max()) or 1.0
        rel = lambda p, q: float(np.abs(p - q).max() / scale)
        r = dict(size=size, device=a.device, substeps=T * mpm.SUBSTEPS, hand_vs_hand=rel(*g["hand"]),
                 warp_vs_warp=rel(*g["warp"]), hand_vs_warp=rel(g["hand"][0], g["warp"][0]))
        print(json.dumps(r), flush=True)
        out.append(r)
    if a.json:
        Path(a.json).write_text(json.dumps(out, indent=1))


if __name__ == "__main__":
    main()
