"""Copy psag/ to DIR with the two edits warp 1.0.2 needs to compile psag/sim/kernels.py.

    python3 benchmarks/warp102_psag.py /tmp/psag102 && export PYTHONPATH=/tmp/psag102:$PYTHONPATH

The engine (psag/sim) is used unchanged everywhere else; on warp 1.0.2 it fails at import:
  1. ``from __future__ import annotations`` turns the kernels' type hints into strings, which warp
     1.0.2 cannot resolve ("Failed to determine type code for argument 'p' of function sdf_box:
     Unrecognized type 'wp.vec3'"): the line is dropped (no other effect in that file).
  2. ``wp.isnan`` / ``wp.isinf`` do not exist in 1.0.2 kernels (state_health): replaced by
     comparisons that are false for NaN and inf (``not (s <= 1e30)``), the same test without
     fast-math, which warp does not enable.
Each edit must match exactly once, or this script fails.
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
    for old, new in EDITS:
        if src.count(old) != 1:
            sys.exit(f"warp102_psag: expected one {old!r} in psag/sim/kernels.py, found {src.count(old)}")
        src = src.replace(old, new)
    k.write_text(src)
    print(f"warp102_psag: patched copy of psag at {out / 'psag'} ({len(EDITS)} edits in sim/kernels.py)")


if __name__ == "__main__":
    main(sys.argv[1])
