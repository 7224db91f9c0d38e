"""Copy psag/ to DIR with the two edits warp 1.0.2 needs to compile psag/sim/kernels.py.

    python3 benchmarks/warp102_psag.py /tmp/psag102 && export PYTHONPATH=/tmp/psag102:$PYTHONPATH

The engine (psag/sim) is used unchanged everywhere else; on warp 1.0.2 it fails at import:
  1. ``from __future__ import annotations`` turns the kernels' type hints into strings, which warp
     1.0.2 cannot resolve ("Failed to determine type code for argument 'p' of function sdf_box:
     Unrecognized type 'wp.vec3'"): the line is dropped (no other effect in that file).
  2. ``wp.isnan`` / ``wp.isinf`` do not exist in 1.0.2 kernels (state_health): replaced by
     comparisons that are false for NaN and inf (``not (s <= 1e30)``), the same test without
     fast-math, which warp does not enable.
Each edit is applied where its text is found (at most once); psag/sim from 3524110 on needs neither.
"""
import shutil
import sys
from pathlib import Path

EDITS = [
    ("from __future__ import annotations\n", ""),
    ("if wp.isnan(s) or wp.isinf(s) or wp.isnan(xs) or wp.isinf(xs):",
     "if not (s <= 1.0e30) or not (xs <= 1.0e30 and xs >= -1.0e30):"),
]


def main(dst: str) -> None:
    root = Path(__file__).resolve().parents[1]
    out = Path(dst)
    if (out / "psag").exists():
        shutil.rmtree(out / "psag")
    shutil.copytree(root / "psag", out / "psag", ignore=shutil.ignore_patterns("__pycache__"))
    k = out / "psag" / "sim" / "kernels.py"
    src = k.read_text()
    done = 0
    for old, new in EDITS:
        n = src.count(old)
        if n > 1:
            sys.exit(f"warp102_psag: expected at most one {old!r} in psag/sim/kernels.py, found {n}")
        if n == 0:  # psag/sim already compiles on 1.0.2 here (fixed upstream in 3524110)
            continue
        src = src.replace(old, new)
        done += 1
    k.write_text(src)
    print(f"warp102_psag: copy of psag at {out / 'psag'} ({done} of {len(EDITS)} edits needed in sim/kernels.py)")


if __name__ == "__main__":
    main(sys.argv[1])
