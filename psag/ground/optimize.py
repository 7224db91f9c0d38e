"""Eq. 1 per subtask: Adam on the actuated nodes' twists, goal = the next subtask's initial relations.

Subtasks run in time order; each starts from the twin's state where the previous one ended (with
its optimized twists). A subtask in which no actuated node touches material in the PSAG (during it
or at its goal) is replayed with its reference twists: its C and E are zero, and its D is smallest
at the reference up to the engine's integration. Otherwise the twists of its action steps are the
variables: `iterations` Adam steps on loss = lambda1 (C + separation) + lambda2 D + lambda3 E, each
from one rollout with gradients and the engine's backward pass, then one last rollout of the
updated twists. An iterate that lowers the best loss by less than the fraction `plateau` ends the
subtask's steps there: a backward pass costs about four rollouts (cutting_vegetable's twin), and in
the default runs of three videos the steps after such a stall lowered a subtask's loss by at most
about 2 %. The best of all
evaluated twists is kept, and the simulator is put where its rollout ended (from that rollout's
last state, not by running it again). A diverged rollout or a non-finite gradient is a GroundError
naming the video, the subtask and the iteration.
"""
from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np

import psag.sim as sim
from psag.ground import losses as L
from psag.ground.actions import Schedule, limit_speed, material_nodes, reference_poses, twists_from_poses
from psag.ground.config import GroundConfig
from psag.ground.errors import GroundError
from psag.ground.reference import Psag, pose_matrix
from psag.ground.twin import Twin

TERMS = ("C", "separation", "D", "E")


@dataclass
class Goal:
    subtask: int
    steps: np.ndarray                                   # action steps of the subtask
    pairs: list[tuple[str, str, np.ndarray]]            # (collider node, body, PSAG contact points at the goal)
    cut: tuple[str, np.ndarray, np.ndarray] | None      # (body, centroid of one piece, of the other)
    contact: bool                                       # an actuated node touches material in it


@dataclass
class Grounding:
    twin: Twin
    schedule: Schedule
    reference_twists: np.ndarray                        # (K, n_tools, 6)
    twists: np.ndarray                                  # (K, n_tools, 6) optimized
    poses: np.ndarray                                   # (K + 1, n_colliders, 7) at step boundaries
    wrench: np.ndarray                                  # (K, n_colliders, 6) by the material on each collider
                                                        # (physical_forces: measured without mass scaling)
    work: np.ndarray                                    # (K, n_colliders)
    history: list[dict] = field(default_factory=list)   # per subtask and iteration: the loss terms
    limited: int = 0                                    # reference twists slowed to the engine's stable speed
    seconds: dict = field(default_factory=dict)


def root_of(psag: Psag, n: str) -> str:
    while psag.tracks.get(n) is not None and psag.tracks[n].parent:
        n = psag.tracks[n].parent
    return n


def make_goals(psag: Psag, twin: Twin, sched: Schedule) -> list[Goal]:
    mat = material_nodes(psag)
    out = []
    for s in psag.subtasks:
        steps = sched.steps_of(s.index)
        if len(steps) == 0:
            continue
        gf = s.goal_frame if s.goal_frame is not None else min(s.end_frame, len(psag.times) - 1)
        pairs = []
        for a, b in s.goal_contacts:
            for col, body in ((a, b), (b, a)):
                if col in twin.colliders and body in mat and root_of(psag, body) in twin.bodies:
                    pts = [c.points for c in psag.contacts_at(gf) if {c.src, c.dst} == {a, b}]
                    if pts:
                        pairs.append((col, root_of(psag, body), np.concatenate(pts)))
        cut = None
        for f, parent, child in psag.splits:
            if s.start_frame < f <= gf and root_of(psag, parent) in twin.bodies:
                t = float(psag.times[gf])
                cut = (root_of(psag, parent), psag.tracks[child].pose_at(t)[:3, 3], psag.tracks[parent].pose_at(t)[:3, 3])
        contact = any(s.start_frame <= c.frame <= gf and ({c.src, c.dst} & set(twin.actuated)) and ({c.src, c.dst} & mat)
                      for c in psag.contacts)
        out.append(Goal(s.index, steps, pairs, cut, bool(contact)))
    return out


def _pose_rows(rows: np.ndarray) -> np.ndarray:
    return np.stack([pose_matrix(r[:3], r[3:]) for r in rows])


class Problem:
    """Loss terms and gradients of one subtask's rollout."""

    def __init__(self, twin: Twin, sim_: sim.Simulator, cfg: GroundConfig, goal: Goal,
                 tool_refs: np.ndarray, body_refs: dict[str, np.ndarray], split_step: dict[str, int]):
        self.twin, self.sim, self.cfg, self.goal = twin, sim_, cfg, goal
        self.tool_refs = tool_refs                      # (n_tools, n_steps, 4, 4) pose ending each step
        self.body_refs = body_refs                      # body -> (n_steps, 3) reference centroid ending each step
        self.split_step = split_step                    # body -> first step whose end follows its first split
        self.T = sim_.cfg.step_duration
        self.cols = [sim_.collider_names.index(n) for n in twin.actuated]

    def terms(self, r: sim.Rollout, tw: np.ndarray, with_grad: bool = True):
        cfg, s, goal = self.cfg, self.sim, self.goal
        n_s = len(goal.steps)
        ell = cfg.rotation_length_m
        out = dict.fromkeys(TERMS, 0.0)
        gx: dict[str, dict[int, np.ndarray]] = {k: {} for k in TERMS}
        gtw = {k: np.zeros_like(tw) for k in TERMS}
        # D: actuated nodes' poses (functions of the twists alone) ...
        for j, c in enumerate(self.cols):
            P = _pose_rows(r.poses[1:, c])
            d, gp, gth = L.pose_distance(P, self.tool_refs[j], ell)
            out["D"] += float(d.mean())
            gtw["D"][:, j] += L.pose_grad_to_twists(gp, gth, P, self.T) / n_s
        # ... and the bodies' centroids (through the engine), up to the body's first split
        for b, ref in self.body_refs.items():
            for k in range(n_s):
                if goal.steps[k] >= self.split_step.get(b, 10 ** 9) or not np.all(np.isfinite(ref[k])):
                    continue
                st = r.states[k]
                sel = st.of(b)
                c = st.x[sel].mean(0)
                out["D"] += float(np.sum((c - ref[k]) ** 2)) / ell ** 2 / n_s
                g = np.zeros_like(st.x, dtype=np.float64)
                g[sel] = 2.0 * (c - ref[k]) / ell ** 2 / n_s / sel.sum()
                gx["D"][k] = gx["D"].get(k, 0) + g
        last = r.states[n_s - 1]
        # C: contact distributions at the goal
        for col, body, pts in goal.pairs:
            ci = s.collider_names.index(col)
            sel = last.of(body)
            x = last.x[sel].astype(np.float64)
            pos, quat = r.poses[-1, ci, :3], r.poses[-1, ci, 3:]
            phi, g = L.sdf_and_grad(s.colliders[ci], pos, quat, x, 0.05 * s.dx)
            q, dw, w_sum = L.target_distribution(x, pts, cfg.contact_sigma_m)
            kl, dphi, dq = L.contact_kl(phi, q, cfg.contact_tau_cells * s.dx, dw, w_sum)
            out["C"] += kl
            full = np.zeros_like(last.x, dtype=np.float64)
            full[sel] = dphi[:, None] * g + dq
            gx["C"][n_s - 1] = gx["C"].get(n_s - 1, 0) + full
            if col in self.twin.actuated:
                j = self.twin.actuated.index(col)
                gp = np.zeros((n_s, 3))
                gth = np.zeros((n_s, 3))
                gp[-1] = -(dphi[:, None] * g).sum(0)
                gth[-1] = (dphi[:, None] * np.cross(g, x - pos)).sum(0)
                gtw["C"][:, j] += L.pose_grad_to_twists(gp, gth, _pose_rows(r.poses[1:, ci]), self.T)
        # separation of a cut's parts at the goal
        if goal.cut is not None:
            body, ca, cb = goal.cut
            sel = last.of(body)
            x = last.x[sel].astype(np.float64)
            cost, g = L.separation(x, L.cut_sides(x, ca, cb), cfg.separation_gap_cells * s.dx)
            out["separation"] = cost
            full = np.zeros_like(last.x, dtype=np.float64)
            full[sel] = g
            gx["separation"][n_s - 1] = full
        # E: the work of the actions on the material
        W, dW = L.work(r.wrench[:, self.cols], tw, self.T)
        out["E"] = float(W.sum())
        gtw["E"] = dW
        lam = {"C": cfg.lambda1, "separation": cfg.lambda1, "D": cfg.lambda2, "E": cfg.lambda3}
        out["total"] = float(sum(lam[k] * out[k] for k in TERMS))
        if not with_grad:
            return out, None, None
        state_grads: dict[int, dict[str, np.ndarray]] = {}
        for k_term, per_step in gx.items():
            for k, g in per_step.items():
                if lam[k_term] == 0:
                    continue
                acc = state_grads.setdefault(k, {"x": np.zeros_like(last.x, dtype=np.float64)})
                acc["x"] += lam[k_term] * g
        direct = sum(lam[k] * gtw[k] for k in TERMS)
        return out, state_grads, direct


def checkpoint_segment(segment: int, simulator) -> int:
    """The backward's checkpoint spacing for this simulator: ground.segment as it is on the CPU; with
    CUDA graphs, rounded to whole action steps (at least one), so the grad rollout runs in pieces of one
    length, one captured graph, not one per distinct piece (reports/bench/mpm.md: CUDA fwd+bwd 5.1-5.9x
    the forward at segment 32 against 3.9-4.5x at 50, with 25 substeps a step)."""
    if not getattr(simulator, "cuda_graphs", False):
        return segment
    S = simulator.cfg.substeps
    return max(1, round(segment / S)) * S


def _adam(cfg: GroundConfig):
    b1, b2, eps = 0.9, 0.999, 1e-8
    state = {"m": None, "v": None, "t": 0}

    def step(x, g):
        if state["m"] is None:
            state["m"], state["v"] = np.zeros_like(x), np.zeros_like(x)
        state["t"] += 1
        state["m"] = b1 * state["m"] + (1 - b1) * g
        state["v"] = b2 * state["v"] + (1 - b2) * g * g
        mh = state["m"] / (1 - b1 ** state["t"])
        vh = state["v"] / (1 - b2 ** state["t"])
        return x - cfg.lr * mh / (np.sqrt(vh) + eps)
    return step


def ground(psag: Psag, twin: Twin, sched: Schedule, cfg: GroundConfig, sigma_frames: float,
           progress: bool = False) -> Grounding:
    video = psag.video
    s = sim.Simulator(twin.scene, device=cfg.device)
    times = sched.times()
    refs = np.stack([reference_poses(psag, n, times, sigma_frames) for n in twin.actuated])
    ref_tw = np.stack([twists_from_poses(P, sched.dt) for P in refs], axis=1)        # (K, n_tools, 6)
    radius = [0.5 * float(np.linalg.norm(psag.tracks[n].scale[0])) for n in twin.actuated]
    limited = 0
    for j in range(len(twin.actuated)):
        ref_tw[:, j], nl = limit_speed(ref_tw[:, j], radius[j], twin.dx, s.cfg.dt)
        limited += nl
    body_refs_all = {b: _seen_centroids(psag.tracks[b].smoothed(sigma_frames), times[1:]) for b in twin.bodies}
    split_step = {}
    for f, parent, _ in psag.splits:
        b = root_of(psag, parent)
        k = int(np.searchsorted(times[1:], psag.times[f]))
        split_step[b] = min(split_step.get(b, k), k)
    K = sched.n_steps
    twists = ref_tw.copy()
    poses = np.zeros((K + 1, len(s.collider_names), 7))
    poses[0] = np.array([list(c.pos) + list(c.quat) for c in s.colliders])
    wrench = np.zeros((K, len(s.collider_names), 6))
    work = np.zeros((K, len(s.collider_names)))
    history: list[dict] = []
    clock = {"forward": 0.0, "backward": 0.0}
    for goal in make_goals(psag, twin, sched):
        steps = goal.steps
        problem = Problem(twin, s, cfg, goal, refs[:, steps + 1], {b: r[steps] for b, r in body_refs_all.items()},
                          split_step)
        iters = cfg.iterations if goal.contact else 0
        tw_best, r_best, rows = optimize_subtask(problem, ref_tw[steps], iters, radius, video, clock)
        history += rows
        twists[steps] = tw_best
        poses[steps + 1] = r_best.poses[1:]
        wrench[steps], work[steps] = r_best.wrench, r_best.work
    measured = _physical_forces(twin, cfg, twists, video, clock) if cfg.physical_forces else None
    if measured is not None:
        wrench, work = measured
    return Grounding(twin, sched, ref_tw, twists, poses, wrench, work, history, limited,
                     {k: round(v, 2) for k, v in clock.items()})


def _physical_forces(twin: Twin, cfg: GroundConfig, twists: np.ndarray, video: str, clock: dict):
    """The wrench and work of the optimized twists in the twin without mass scaling (twin.force_scene),
    or those of the optimization's rollouts where it has none."""
    from psag.ground.twin import force_scene

    scene = force_scene(twin, cfg)
    if scene is None:
        return None
    t = time.perf_counter()
    try:
        r = sim.Simulator(scene, device=cfg.device).rollout(twists, record=[])
    except sim.SimulationDiverged as exc:
        raise GroundError(f"video {video!r}: the rollout that measures the forces (no mass scaling): {exc}") from None
    clock["forces"] = time.perf_counter() - t
    twin.notes.append(f"forces from the optimized twists rolled out at the presets' density and gravity "
                      f"({scene.config.substeps} substeps per action step), not from the mass-scaled optimization")
    return r.wrench, r.work


def _seen_centroids(track, times: np.ndarray) -> np.ndarray:
    """The body's reference centroid at each time, NaN where the PSAG does not see it (no reference)."""
    out = np.stack([track.pose_at(t)[:3, 3] for t in times])
    half = 0.5 * (track.times[1] - track.times[0]) if len(track.times) > 1 else 0.0
    unseen = (times < track.times[0] - half) | (times > track.times[-1] + half)
    out[unseen] = np.nan
    return out


def optimize_subtask(problem: "Problem", tw0: np.ndarray, iters: int, radius: list[float], video: str,
                     clock: dict | None = None):
    """Adam from tw0 (n_steps, n_tools, 6), starting every rollout where the simulator stands now;
    returns the best twists, their rollout and the per-iteration terms. The simulator ends where the
    best twists take it."""
    s, cfg, goal, twin = problem.sim, problem.cfg, problem.goal, problem.twin
    clock = clock if clock is not None else {"forward": 0.0, "backward": 0.0}
    snap = s.snapshot()
    record = list(range(len(tw0)))
    tw = np.array(tw0, float)
    adam = _adam(cfg)
    best, rows = None, []
    for it in range(iters + 1):
        grad = it < iters
        s.restore(snap)
        t = time.perf_counter()
        try:
            r = s.rollout(tw, grad=grad, record=record, segment=checkpoint_segment(cfg.segment, s))
        except sim.SimulationDiverged as exc:
            raise GroundError(f"video {video!r}: subtask {goal.subtask}, iteration {it}: {exc}") from None
        clock["forward"] += time.perf_counter() - t
        terms, sg, direct = problem.terms(r, tw, with_grad=grad)
        row = {"subtask": goal.subtask, "iteration": it, **terms, "grad_norm": None}
        stalled = best is not None and not terms["total"] < best[0] - cfg.plateau * abs(best[0])
        if best is None or terms["total"] < best[0]:
            best = (terms["total"], tw.copy(), r)
        if stalled and cfg.plateau > 0:
            rows.append(row)
            break
        if grad:
            t = time.perf_counter()
            try:
                g = s.backward(r, sg) if sg else None
            except FloatingPointError as exc:
                raise GroundError(f"video {video!r}: subtask {goal.subtask}, iteration {it}: {exc}") from None
            clock["backward"] += time.perf_counter() - t
            total = direct + (g.twists if g is not None else 0.0)
            if not np.all(np.isfinite(total)):
                raise GroundError(f"video {video!r}: subtask {goal.subtask}, iteration {it}: non-finite gradient")
            row["grad_norm"] = float(np.linalg.norm(total))
            tw = adam(tw, total)
            for j in range(len(twin.actuated)):
                tw[:, j] = limit_speed(tw[:, j], radius[j], twin.dx, s.cfg.dt)[0]
        rows.append(row)
    _, tw_best, r_best = best
    if r_best is not r:                 # the simulator stands where the last rollout ended: where the best ended
        s.restore(end_snapshot(snap, r_best, s.cfg.step_duration))
    return tw_best, r_best, rows


def end_snapshot(start: dict, r: sim.Rollout, step_duration: float) -> dict:
    """The simulator's snapshot where rollout r (from snapshot `start`, its last step recorded)
    ended: what re-running it would leave, without re-running it."""
    n = len(r.wrench)
    st = r.states[n - 1]
    t = start["time"]
    for _ in range(n):                  # as the simulator's clock adds it up
        t += step_duration
    return {"state": {"x": st.x.copy(), "v": st.v.copy(), "C": st.C.copy(), "F": st.F.copy()},
            "poses": r.poses[-1].copy(), "time": t, "steps_done": start["steps_done"] + n}
