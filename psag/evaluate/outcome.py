"""Reading one method's outcome folder of a trial (data/execute/<trial>/<method>/, written by psag/execute/runner.py):
status.json, observables.parquet, final_state.npz and world.json, each checked for what the success
checks use. Any problem is an OutcomeError naming the file and what is wrong with it.
"""
from __future__ import annotations

import json
import pathlib
from dataclasses import dataclass

import numpy as np

STATUSES = ("completed", "no_program", "unreachable", "diverged", "force_limit", "error")
OBSERVABLE_COLUMNS = ("time", "tool_force_N", "support_force_N", "tool_contact", "contact_expected", "obstacle_min_m")
FINAL_KEYS = ("x0", "x", "body", "body_names", "mass", "spacing")


class OutcomeError(ValueError):
    """An outcome file is missing or malformed; the message names the file."""


@dataclass(frozen=True)
class FinalState:
    x0: np.ndarray            # (N, 3) first state
    x: np.ndarray             # (N, 3) final state
    body: np.ndarray          # (N,) index into body_names
    body_names: tuple[str, ...]
    mass: np.ndarray          # (N,)
    spacing: float            # particle lattice spacing (m)

    def of(self, name: str) -> np.ndarray:
        if name not in self.body_names:
            raise KeyError(f"no body named {name!r} in the final state (bodies: {list(self.body_names)})")
        return self.body == self.body_names.index(name)


def read_status(folder: pathlib.Path) -> dict:
    path = pathlib.Path(folder) / "status.json"
    st = _json(path)
    if st.get("status") not in STATUSES:
        raise OutcomeError(f"{path}: status {st.get('status')!r} is not one of {list(STATUSES)}")
    return st


def read_observables(folder: pathlib.Path) -> dict[str, np.ndarray]:
    import pyarrow.parquet as pq

    path = pathlib.Path(folder) / "observables.parquet"
    if not path.is_file():
        raise OutcomeError(f"{path}: missing")
    try:
        table = pq.read_table(path)
    except Exception as exc:  # noqa: BLE001 (pyarrow raises several kinds for a corrupt file)
        raise OutcomeError(f"{path}: not a readable Parquet file: {exc}") from None
    missing = [c for c in OBSERVABLE_COLUMNS if c not in table.column_names]
    if missing:
        raise OutcomeError(f"{path}: missing column(s) {missing}")
    if table.num_rows == 0:
        raise OutcomeError(f"{path}: no exchange steps")
    out = {}
    for c in OBSERVABLE_COLUMNS:
        col = table.column(c)
        if col.null_count:
            raise OutcomeError(f"{path}: column {c!r} has {col.null_count} nulls")
        out[c] = col.to_numpy(zero_copy_only=False)
    for c in ("tool_contact", "contact_expected"):
        out[c] = out[c].astype(bool)
    for c in ("tool_force_N", "support_force_N"):
        v = out[c] = out[c].astype(float)
        if not np.all(np.isfinite(v)) or np.any(v < 0):
            raise OutcomeError(f"{path}: column {c!r} must be finite and non-negative (a force magnitude)")
    out["obstacle_min_m"] = out["obstacle_min_m"].astype(float)   # NaN where the task has no obstacle
    return out


def read_final(folder: pathlib.Path) -> FinalState:
    path = pathlib.Path(folder) / "final_state.npz"
    if not path.is_file():
        raise OutcomeError(f"{path}: missing")
    try:
        with np.load(path, allow_pickle=False) as z:
            missing = [k for k in FINAL_KEYS if k not in z.files]
            if missing:
                raise OutcomeError(f"{path}: missing array(s) {missing}")
            d = {k: z[k] for k in FINAL_KEYS}
    except (OSError, ValueError) as exc:
        if isinstance(exc, OutcomeError):
            raise
        raise OutcomeError(f"{path}: not a readable npz file: {exc}") from None
    x0, x = np.asarray(d["x0"], float), np.asarray(d["x"], float)
    n = len(x)
    if x.shape != (n, 3) or x0.shape != (n, 3) or d["body"].shape != (n,) or d["mass"].shape != (n,):
        raise OutcomeError(f"{path}: x0, x must be (N, 3) and body, mass (N,) with one N "
                           f"(got {x0.shape}, {x.shape}, {d['body'].shape}, {d['mass'].shape})")
    if not (np.all(np.isfinite(x)) and np.all(np.isfinite(x0))):
        raise OutcomeError(f"{path}: non-finite particle positions")
    names = tuple(str(s) for s in np.atleast_1d(d["body_names"]))
    body = d["body"].astype(int)
    if n and (body.min() < 0 or body.max() >= len(names)):
        raise OutcomeError(f"{path}: body index outside body_names ({len(names)} names)")
    spacing = float(d["spacing"])
    if not (spacing > 0 and np.isfinite(spacing)):
        raise OutcomeError(f"{path}: spacing must be positive, got {spacing}")
    return FinalState(x0, x, body, names, np.asarray(d["mass"], float), spacing)


def read_world(folder: pathlib.Path) -> dict:
    path = pathlib.Path(folder) / "world.json"
    w = _json(path)
    for key in ("bodies", "colliders"):
        if not isinstance(w.get(key), list):
            raise OutcomeError(f"{path}: {key!r} must be a list")
    return w


def collider(world: dict, name: str, path: pathlib.Path) -> dict:
    for c in world["colliders"]:
        if c.get("name") == name:
            return c
    raise OutcomeError(f"{path}: no collider {name!r} (colliders: {[c.get('name') for c in world['colliders']]})")


def shape(spec: dict, where: str):
    """A psag.sim Shape from world.json's {type, params, pos, quat} (in its collider's frame)."""
    import psag.sim as sim

    if spec.get("type") == "mesh":
        raise OutcomeError(f"{where}: a mesh shape cannot be rebuilt from world.json; give a primitive")
    try:
        params = tuple(float(v) for v in spec["params"]) + (0.0,) * (4 - len(spec["params"]))
        return sim.Shape(spec["type"], params[:4], tuple(spec.get("pos", (0, 0, 0))), tuple(spec.get("quat", (1, 0, 0, 0))))
    except (KeyError, TypeError, ValueError) as exc:
        raise OutcomeError(f"{where}: not a usable shape spec {spec!r}: {exc}") from None


def pose(c: dict, where: str) -> tuple[tuple[float, ...], tuple[float, ...]]:
    try:
        pos, quat = tuple(float(v) for v in c["pos"]), tuple(float(v) for v in c["quat"])
    except (KeyError, TypeError, ValueError):
        raise OutcomeError(f"{where}: collider {c.get('name')!r} needs its final pos (3) and quat (4)") from None
    if len(pos) != 3 or len(quat) != 4:
        raise OutcomeError(f"{where}: collider {c.get('name')!r} needs its final pos (3) and quat (4)")
    return pos, quat


def _json(path: pathlib.Path) -> dict:
    if not path.is_file():
        raise OutcomeError(f"{path}: missing")
    try:
        d = json.loads(path.read_text())
    except json.JSONDecodeError as exc:
        raise OutcomeError(f"{path}: not valid JSON: {exc}") from None
    if not isinstance(d, dict):
        raise OutcomeError(f"{path}: must hold a JSON object")
    return d
