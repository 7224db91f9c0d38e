"""What the methods share: the demonstration read and retargeted (psag.transfer's pieces), the robot
program planned from tool poses, and the PSAG's contact phase mapped onto the program's steps.

Errors of the transfer pieces (no tool in the PSAG, no anchor among the fitted objects, a key pose
out of reach) and of the grounding become MethodError, named by the method.
"""
from __future__ import annotations

import contextlib
import dataclasses
import pathlib
from dataclasses import dataclass

import numpy as np

from psag.execute.methods import MethodContext, MethodError, MethodProgram


@contextlib.contextmanager
def as_method_error(method: str):
    """TransferError / GroundError inside become MethodError naming the method."""
    from psag.ground.errors import GroundError
    from psag.transfer.errors import TransferError
    try:
        yield
    except (TransferError, GroundError) as exc:
        raise MethodError(f"{method}: {exc}") from None


def video_of(ctx: MethodContext) -> str:
    from psag.transfer.run import demo_video
    return demo_video(ctx.transfer, ctx.task)


def library_points(ctx: MethodContext):
    return getattr(ctx.retriever, "points", None)


def retargeted(ctx: MethodContext, psag_dir: pathlib.Path):
    """psag.transfer.run.Retargeted: the demonstration of `psag_dir` NUNOCS-mapped onto the test anchor (of
    the anchor's frames perception cannot tell apart, one whose path the robot follows; a round anchor
    turned to start the tool nearest the robot's start)."""
    from psag.transfer.run import retarget_demo, robot_reach, robot_tool_start
    return retarget_demo(video_of(ctx), pathlib.Path(psag_dir), ctx.model, library_points(ctx), ctx.scene,
                         robot_tool_start(ctx.transfer, ctx.task), getattr(ctx.retriever, "categories", None),
                         robot_reach(ctx.transfer, ctx.task))


def transferred_psag(ctx: MethodContext, rt, psag_dir: pathlib.Path) -> pathlib.Path:
    """The demonstration's PSAG carried into the cell on the test anchor (psag.transfer.transferred):
    work_dir/psag, the input of Eq. 1 in the cell."""
    from psag.transfer.run import write_retargeted_psag
    out = pathlib.Path(ctx.work_dir) / "psag"
    write_retargeted_psag(rt, psag_dir, out, ctx.model, ctx.transfer.match_m)
    return out


LAMBDAS = ("lambda1", "lambda2", "lambda3")


def ground_config(ctx: MethodContext, **fixed):
    """The transfer's Eq. 1 settings with the method's lambdas (params), then what the method fixes."""
    over = {k: float(ctx.params[k]) for k in LAMBDAS if k in ctx.params}
    return dataclasses.replace(ctx.transfer.ground, **{**over, **fixed})


def planned(ctx: MethodContext, X_tool: np.ndarray, times: np.ndarray, force: np.ndarray | None, tool_label: str,
            held_at: np.ndarray | None, method: str, support=None):
    """psag.transfer.run.PlannedProgram of the tool poses X_tool (category frame, cell world) at `times`;
    force None: no force targets (zeros); support: the PSAG's tool-receptacle contact to keep
    (psag.transfer.touch.SupportContact, None: the path's heights as they are)."""
    from psag.transfer.run import plan_program
    has_force = force is not None
    f = np.asarray(force, float) if has_force else np.zeros((len(times), 3))
    with as_method_error(method):
        return plan_program(ctx.transfer, ctx.task, np.asarray(X_tool, float), np.asarray(times) - times[0], f,
                            has_force, tool_label, held_at, support)


@dataclass
class ContactPhase:
    """Per frame of the tool's track in a PSAG: in contact with the object it acts on, and the contact
    normal (unit, pointing from the object towards the tool)."""
    frames: np.ndarray            # (T,) PSAG frames of the tool's rows
    expected: np.ndarray          # (T,) bool
    normal: np.ndarray            # (T,3)
    source: dict                  # how many frames got their normal from where
    partner: str | None           # the node the tool touches most (None: it touches nothing)


def contact_phase(psag_dir: pathlib.Path, tool: str, X_tool: np.ndarray) -> ContactPhase:
    """The tool's contact phase in the PSAG of `psag_dir`: its contact edges with the material (the
    deformable nodes and their pieces; with any node but a hand where it touches no material). The
    normal of a frame in contact is the mean of its edges' contact normals; where those edges carry
    none, the tool's direction of motion into the object (minus its velocity); a frame out of contact
    takes the normal of the nearest frame in contact (what Eq. 2 corrects along when contact comes)."""
    from psag.graph.build import is_hand
    from psag.graph.reader import read_psag
    from psag.shapes.library import DEFORMABLE

    nodes_t, edges_t, _ = read_psag(pathlib.Path(psag_dir))
    nodes = nodes_t.to_pylist()
    frames = np.array(sorted(r["frame"] for r in nodes if r["node"] == tool))
    if len(frames) != len(X_tool):
        raise MethodError(f"contact phase: the PSAG has {len(frames)} frames of {tool!r}, the path {len(X_tool)}")
    first = {}
    for r in sorted(nodes, key=lambda r: r["frame"]):
        first.setdefault(r["node"], r)

    def root(n):
        while first.get(n, {}).get("parent"):
            n = first[n]["parent"]
        return n

    def category(n):
        r = first.get(root(n), first[n])
        return r.get("shape_category") or r["label"]

    material = {n for n in first if category(n) in DEFORMABLE}
    touching = [e for e in edges_t.to_pylist() if e["relation"] == "contact" and e["contact"]
                and tool in (e["src"], e["dst"]) and not is_hand(e["dst"] if e["src"] == tool else e["src"])]
    on_material = [e for e in touching if (e["dst"] if e["src"] == tool else e["src"]) in material]
    edges = on_material or touching
    at = {int(f): k for k, f in enumerate(frames)}
    expected = np.zeros(len(frames), bool)
    normal = np.full((len(frames), 3), np.nan)
    acc = np.zeros((len(frames), 3))
    for e in edges:
        k = at.get(int(e["frame"]))
        if k is None:
            continue
        expected[k] = True
        if e["contact_normal"] is not None:
            n = np.asarray(e["contact_normal"], float)          # from dst towards src
            acc[k] += n if e["src"] == tool else -n
    p = np.asarray(X_tool, float)[:, :3, 3]
    v = np.gradient(p, axis=0) if len(p) > 1 else np.zeros_like(p)
    source = {"psag_edges": 0, "motion_direction": 0, "nearest_contact_frame": 0}
    for k in np.flatnonzero(expected):
        if np.linalg.norm(acc[k]) > 1e-9:
            normal[k], source["psag_edges"] = acc[k] / np.linalg.norm(acc[k]), source["psag_edges"] + 1
        elif np.linalg.norm(v[k]) > 1e-9:
            normal[k], source["motion_direction"] = -v[k] / np.linalg.norm(v[k]), source["motion_direction"] + 1
    known = np.flatnonzero(np.isfinite(normal[:, 0]))
    for k in range(len(frames)):
        if np.isfinite(normal[k, 0]):
            continue
        if len(known):
            normal[k] = normal[known[np.argmin(np.abs(known - k))]]
            source["nearest_contact_frame"] += 1
        else:                        # no contact normal anywhere: the motion direction, else the table normal
            n = -v[k] if np.linalg.norm(v[k]) > 1e-9 else np.array([0.0, 0.0, 1.0])
            normal[k] = n / np.linalg.norm(n)
            source["motion_direction"] += 1
    count: dict[str, int] = {}
    for e in edges:
        other = e["dst"] if e["src"] == tool else e["src"]
        count[other] = count.get(other, 0) + 1
    partner = min(count, key=lambda n: (-count[n], n)) if count else None
    return ContactPhase(frames, expected, normal, source, partner)


def step_frames(pp) -> np.ndarray:
    """(S,) index into the planned trajectory of each control step of the tool arm: the nearest key."""
    ap = pp.program.arms[pp.arm]
    idx = np.interp(ap.t, pp.key_times, pp.key_frames)
    return np.rint(idx).astype(int)


def method_program(pp, phase: ContactPhase, control: str, notes: dict) -> MethodProgram:
    """The MethodProgram of a planned program: per step of the tool arm the contact phase and, for
    hybrid control, the contact normal."""
    k = step_frames(pp)
    normal = phase.normal[k] if control == "hybrid" else None
    ap = pp.program.arms[pp.arm]
    key_steps = np.rint((np.asarray(pp.key_times) - pp.key_times[0]) / pp.program.control_dt).astype(int)
    notes = {**notes, "program": pp.facts, "key_steps": np.minimum(key_steps, len(ap.t) - 1).tolist(),
             "contact_frames": int(phase.expected.sum()),
             "contact_normal_from": phase.source if control == "hybrid" else None}
    return MethodProgram(pp.program, control, normal, phase.expected[k].copy(), notes)
