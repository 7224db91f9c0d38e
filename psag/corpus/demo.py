"""One demonstration: simulate the scripted task, render every frame, record the ground truth.

`simulate_and_render` is pure of file I/O: it returns the frames and the ground-truth rows in
memory (a few MB at the default size); psag.corpus.io writes them.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from tqdm import tqdm

import psag.sim as sim
from psag.corpus import groundtruth as G
from psag.corpus.camera import Camera, handheld_path
from psag.contracts.psag_tables import ROLES
from psag.corpus.config import CorpusConfig
from psag.corpus.errors import CorpusError
from psag.corpus.render import Particles, render, rigid_instance
from psag.corpus.scripts import Plan, plan, twist_towards
from psag.corpus.success import evaluate
from psag.geometry import pose_matrix, pose_of, quat
from psag.corpus.world import World, hand_mesh, room_meshes

ROLE_ORDER = {role: i for i, role in enumerate(ROLES)}


@dataclass
class Recording:
    world: World
    plan: Plan
    times: np.ndarray
    cameras: list[Camera]
    rgb: list[np.ndarray] = field(default_factory=list)
    depth: list[np.ndarray] = field(default_factory=list)
    instance: list[np.ndarray] = field(default_factory=list)
    particles: list[np.ndarray] = field(default_factory=list)      # (N,3) per frame
    particle_ids: list[np.ndarray] = field(default_factory=list)   # (N,) mask id per frame
    nodes: list[dict] = field(default_factory=list)
    contacts: list[tuple[int, G.Contact]] = field(default_factory=list)
    splits: list[tuple[int, str, str]] = field(default_factory=list)
    wrench: list[dict] = field(default_factory=list)
    labels: dict[int, str] = field(default_factory=dict)
    outcome: dict = field(default_factory=dict)
    threshold: float = 0.0        # contact distance (m)
    fps: float = 0.0


def _hand_pose(world: World, hand, tool_pose: np.ndarray, t: float, p: Plan,
               own_pose: np.ndarray | None = None) -> tuple[np.ndarray, float]:
    """World pose and finger closure of a hand at time t (reaching during the approach); a holding
    hand the script moves (`own_pose`, its collider's pose) carries what it holds."""
    if hand.grasps is None:
        return (hand.pose if own_pose is None else own_pose), hand.closure
    g = world.geometry[hand.grasps].grasp
    grasp = tool_pose @ pose_matrix(g[0], g[1])
    a = 1.0 if p.approach_end <= 0 else float(np.clip(t / p.approach_end, 0, 1))
    reach = min(1.0, a / 0.7)
    s = reach * reach * (3 - 2 * reach)
    out = grasp.copy()
    out[:3, 3] += (1 - s) * np.asarray(hand.approach, float)
    closure = hand.closure * float(np.clip((a - 0.5) / 0.5, 0, 1))
    return out, closure


def simulate_and_render(world: World, cfg: CorpusConfig, seconds: float, seed: int, video: str,
                        progress: bool = True) -> Recording:
    spec = world.spec
    p = plan(spec, seconds, video)
    fps = cfg.render.fps
    n_frames = max(2, int(round(seconds * fps)))
    times = np.arange(n_frames) / fps
    hfov = cfg.render.hfov_deg if spec.camera.hfov_deg is None else spec.camera.hfov_deg
    cams = handheld_path(spec.camera.eye, spec.camera.target, times, cfg.render.width, cfg.render.height,
                         hfov, cfg.render.shake_m,
                         cfg.render.shake_deg, seed)
    rec = Recording(world, p, times, cams, threshold=cfg.gt.contact_threshold_m, fps=fps)
    s = sim.Simulator(world.sim_scene, device=cfg.sim.device)
    tools = s.tool_names
    if sorted(tools) != sorted(p.movers):
        raise CorpusError(f"video {video!r}: the script moves {p.movers} but the scene's tools are {tools}")
    rec.labels = {i: n for n, i in world.instance_ids.items()}

    def new_id(name: str) -> int:
        i = max(rec.labels) + 1
        rec.labels[i] = name
        return i

    radius = world.spacing / 2
    trackers = {b: G.PieceTracker(b, world.instance_ids[b], new_id, cfg.gt.link_cells * world.spacing,
                                  cfg.gt.piece_min_fraction)
                for b in world.bodies}
    rigid_meshes = {n: g.mesh for n, g in world.geometry.items() if spec.object(n).physics != "material"}
    samples = {n: G.surface_samples(m, cfg.gt.surface_samples, seed) for n, m in rigid_meshes.items()}
    room = [rigid_instance(0, m, c, tex, np.eye(4)) for m, c, tex in room_meshes(spec)]
    colors = np.concatenate([world.bodies[b].colors for b in world.bodies])
    step_dt = world.sim_scene.config.step_duration
    first = s.state()
    avoid = spec.success.get("avoid")
    avoid_min = None
    static_contacts: list[G.Contact] = []
    bar = tqdm(total=n_frames, desc=f"corpus {video}", unit="frame", disable=not progress, leave=False)
    for f in range(n_frames):
        t = times[f]
        wrench = np.zeros((len(s.collider_names), 6))
        work = np.zeros(len(s.collider_names))
        if f > 0:
            for k in range(cfg.sim.steps_per_frame):
                tk = times[f - 1] + (k + 1) * step_dt
                twists = np.stack([twist_towards(pose_matrix(*s.tool_pose(n)), p.pose_at(tk, n), step_dt)
                                   for n in tools])
                try:
                    r = s.step(twists)
                except sim.SimulationDiverged as exc:
                    raise CorpusError(f"video {video!r}: simulation diverged at frame {f}: {exc}") from None
                wrench += r.wrench / cfg.sim.steps_per_frame
                work += r.work
        state = s.state()
        tool_poses = {n: pose_matrix(*s.tool_pose(n)) for n in tools}
        poses = {n: tool_poses.get(n, spec.object(n).pose) for n in rigid_meshes}
        ids = np.zeros(len(state.x), np.uint16)
        pieces: dict[str, tuple[G.Piece, str]] = {}
        for b, tr in trackers.items():
            sel = state.of(b)
            body_pieces, body_ids = tr.update(state)
            ids[sel] = body_ids
            for pc in body_pieces:
                pieces[pc.node] = (pc, b)
            rec.splits += [(f, a, c) for a, c in tr.splits]
        # --- render
        inst = list(room)
        for n, m in rigid_meshes.items():
            g = world.geometry[n]
            inst.append(rigid_instance(world.instance_ids[n], m, g.color, g.texture, poses[n]))
        hand_meshes = {}
        for h in world.hands:
            tool_pose = poses.get(h.grasps, np.eye(4)) if h.grasps else None
            hp, closure = _hand_pose(world, h, tool_pose, t, p, tool_poses.get(h.name))
            radius_g = world.geometry[h.grasps].grasp[2] if h.grasps else float(h.size.get("grasp_radius", 0.02))
            hm = hand_mesh(closure, radius_g)
            hand_meshes[h.name] = (hm, hp)
            inst.append(rigid_instance(world.instance_ids[h.name], hm, h.color or (0.87, 0.68, 0.55), "skin", hp))
        frame = render(cams[f], inst, Particles(state.x, colors, ids, radius * 1.5), spec.light)
        rec.rgb.append(frame.rgb)
        rec.depth.append(frame.depth)
        rec.instance.append(frame.instance)
        rec.particles.append(state.x.copy())
        rec.particle_ids.append(ids)
        # --- ground truth rows
        ents = []
        for n, m in rigid_meshes.items():
            ents.append(G.rigid_entity(n, m, samples[n], poses[n]))
            c, axes = poses[n][:3, 3], poses[n][:3, :3]
            v = np.asarray(m.vertices)
            ext = v.max(0) - v.min(0)
            rec.nodes.append(_node_row(f, t, n, spec.object(n), None, c, axes, ext, None))
        for h, (hm, hp) in hand_meshes.items():
            hs = G.surface_samples(hm, cfg.gt.surface_samples // 2, seed)
            ents.append(G.rigid_entity(h, hm, hs, hp))
            v = np.asarray(hm.vertices)
            rec.nodes.append(_node_row(f, t, h, spec.object(h), None, hp[:3, 3], hp[:3, :3], v.max(0) - v.min(0), None))
        for node, (pc, b) in pieces.items():
            pts = state.x[state.of(b)][pc.members]
            c, axes, ext, _ = G.principal_frame(pts, pc.axes)
            pc.axes = axes
            rec.nodes.append(_node_row(f, t, node, spec.object(b), pc.parent, c, axes, ext, len(pts)))
            ents.append(G.material_entity(node, pts, radius))
        ents.sort(key=lambda e: (ROLE_ORDER[_role(spec, e.name)], e.name))
        near = 3 * cfg.gt.contact_threshold_m
        still = {n for n in rigid_meshes if spec.object(n).physics in ("none", "static")}
        rec.contacts += [(f, c) for c in static_contacts]
        for i in range(len(ents)):
            for j in range(i + 1, len(ents)):
                pair_still = ents[i].name in still and ents[j].name in still
                if pair_still and f > 0:
                    continue   # two still objects: their contact is that of frame 0
                c = G.contact(ents[i], ents[j], cfg.gt.contact_threshold_m, near)
                if c is not None:
                    rec.contacts.append((f, c))
                    if pair_still:
                        static_contacts.append(c)
        if avoid:
            tool_pts = next(e.points for e in ents if e.name == avoid["tool"])
            d = float(sim.observables.signed_distance(s, avoid["obstacle"], tool_pts).min())
            avoid_min = d if avoid_min is None else min(avoid_min, d)
        for ci, name in enumerate(s.collider_names):
            at = tool_poses.get(name, poses.get(name))
            rec.wrench.append(dict(frame=f, time=float(t), collider=name, force=wrench[ci, :3].tolist(),
                                   torque=wrench[ci, 3:].tolist(), work=float(work[ci]),
                                   origin=pose_of(at)[0].tolist() if at is not None else [0.0, 0, 0]))
        bar.update(1)
    bar.close()
    final_pieces = {b: len(tr.pieces) for b, tr in trackers.items()}
    rec.outcome = evaluate(spec, s, first, final_pieces, avoid_min, video)
    return rec


def _role(spec, node: str) -> str:
    base = node.split(".")[0]
    return spec.object(base).role


def _node_row(f, t, node, ospec, parent, c, axes, ext, n_points) -> dict:
    return dict(frame=f, time=float(t), node=node, label=ospec.label or ospec.kind, role=ospec.role,
                parent=parent, pos_world=np.asarray(c, float).tolist(), quat_world=quat(axes).tolist(),
                scale=np.asarray(ext, float).tolist(), n_points=n_points)
