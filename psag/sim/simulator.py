"""The MLS-MPM simulator: stepping, rollouts, and the checkpointed backward pass."""
from __future__ import annotations

import math
import os
import warnings
from dataclasses import dataclass, field

import numpy as np
import warp as wp

from . import adjoints as A
from . import kernels as K
from .p2g import p2g
from .diagnostics import SimulationDiverged, diagnose
from .init import ensure_warp
from .scene import Scene
from .state import DeviceState, ParticleState


@dataclass
class StepResult:
    """Per collider (scene order): wrench = (force N, torque N m) exerted by the material on it,
    world frame, torque about the collider origin, averaged over the step; work [J] it did."""

    wrench: np.ndarray
    work: np.ndarray


@dataclass
class Rollout:
    wrench: np.ndarray  # (T, n_colliders, 6)
    work: np.ndarray  # (T, n_colliders)
    poses: np.ndarray  # (T + 1, n_colliders, 7): position, quaternion w-x-y-z at action step ends
    states: dict[int, ParticleState]  # recorded states after action step k
    grad: bool = False
    _tape: dict = field(default_factory=dict, repr=False)


@dataclass
class Gradients:
    twists: np.ndarray  # (T, n_tools, 6) dL/d twist
    initial_pose: dict[str, np.ndarray]  # collider -> (7,) dL/d (position, quaternion w-x-y-z)
    material: dict[str, dict[str, float]]  # material -> {"E", "yield_stress", "viscosity"}
    initial_state: dict[str, np.ndarray]  # dL/d initial x, v, C, F


class _Grid:
    """Scratch grid of one substep: momentum, mass, friction, one velocity stage per pass."""

    def __init__(self, shape, n_stages: int, device, requires_grad: bool):
        self.mv = wp.zeros(shape, dtype=wp.vec3, device=device, requires_grad=requires_grad)
        self.m = wp.zeros(shape, dtype=float, device=device, requires_grad=requires_grad)
        self.mu = wp.zeros(shape, dtype=float, device=device, requires_grad=requires_grad)
        self.v = [wp.zeros(shape, dtype=wp.vec3, device=device, requires_grad=requires_grad)
                  for _ in range(n_stages)]
        # the backward's: per collider pass, the nodes its contact acts on (kernels.contact_mask)
        self.near = [wp.zeros(shape, dtype=int, device=device) for _ in range(n_stages if requires_grad else 0)]

    def arrays(self):
        return [self.mv, self.m, self.mu, *self.v]

    def clear(self) -> None:
        self.mv.zero_()
        self.m.zero_()
        self.mu.zero_()

    def zero_grad(self) -> None:
        for a in self.arrays():
            if a.grad is not None:
                a.grad.zero_()


class _Accum:
    def __init__(self, n: int, device):
        self.impulse = wp.zeros(max(n, 1), dtype=wp.vec3, device=device)
        self.ang = wp.zeros(max(n, 1), dtype=wp.vec3, device=device)
        self.work = wp.zeros(max(n, 1), dtype=float, device=device)

    def zero(self) -> None:
        self.impulse.zero_()
        self.ang.zero_()
        self.work.zero_()


class Simulator:
    """``cuda_graphs``: on a CUDA device, replay each run of substeps as one captured CUDA graph
    (default on; ``PSAG_SIM_CUDA_GRAPHS=0`` turns it off). Launching a substep's kernels one by one
    from Python costs more than the GPU work itself at the sizes optimization uses."""

    def __init__(self, scene: Scene, device: str = "cpu", cuda_graphs: bool | None = None, adjoints: str = "hand"):
        """``adjoints``: "hand" (adjoints.py: the transfers' reverse kernels) or "warp" (warp's
        generated adjoints of every kernel; the reference the hand-written ones are tested against)."""
        ensure_warp()
        if adjoints not in ("hand", "warp"):
            raise ValueError(f"Simulator: adjoints must be 'hand' or 'warp', got {adjoints!r}")
        self.adjoints = adjoints
        self.scene = scene
        self.cfg = cfg = scene.config
        self.device = wp.get_device(device)
        self.dx = cfg.dx
        self.inv_dx = 1.0 / cfg.dx
        self._softness = cfg.contact_softness * cfg.dx
        self._stick_depth = cfg.stick_depth * cfg.dx
        self.lo = wp.vec3(*cfg.box_lo)
        self.grid_shape = cfg.grid_shape
        self.colliders = scene.colliders
        self.collider_names = [c.name for c in self.colliders]
        self.tool_names = [c.name for c in self.colliders if c.kinematic]
        self._tool_cols = [i for i, c in enumerate(self.colliders) if c.kinematic]
        self.n_col = len(self.colliders)
        self.time = 0.0
        self.steps_done = 0
        self._build_particles()
        self._build_shapes()
        self._n_stages = max(len(self._shapes), 1)  # one grid velocity per collider pass
        self._grid = _Grid(self.grid_shape, self._n_stages, self.device, False)
        self._unread_v = wp.zeros((1, 1, 1), dtype=wp.vec3, device=self.device)  # the first pass's v_in
        self._states = [self._new_state(False), self._new_state(False)]
        self._states[0].load(self._initial)
        # substep cursor (pose row, twist row), advanced on the device; the step's reachable node boxes
        self._rows = wp.zeros((1, 2), dtype=int, device=self.device)
        self._boxes = wp.zeros((1, max(len(self._shapes), 1), 6), dtype=int, device=self.device)
        if cuda_graphs is None:
            cuda_graphs = os.environ.get("PSAG_SIM_CUDA_GRAPHS", "1") != "0"
        self.cuda_graphs = bool(cuda_graphs) and self.device.is_cuda
        self._graphs: dict = {}  # step()'s graphs, one per state parity
        self._acc = _Accum(self.n_col, self.device)
        self._health = wp.zeros(2, dtype=float, device=self.device)
        rows = cfg.substeps + 1
        self._poses = wp.zeros((rows, max(self.n_col, 1)), dtype=wp.transform, device=self.device)
        self._twists = wp.zeros((1, max(self.n_col, 1)), dtype=wp.spatial_vector, device=self.device)
        self._pose_host = np.array([list(c.pos) + list(c.quat) for c in self.colliders], np.float64).reshape(-1, 7)
        self._write_pose_row(self._poses, 0, self._pose_host)

    # ------------------------------------------------------------------------------ set-up
    def _build_particles(self) -> None:
        scene, cfg = self.scene, self.cfg
        mats = scene.materials
        self.material_names = [m.name for m in mats]
        xs, vs, bid, mid = [], [], [], []
        for bi, b in enumerate(scene.bodies):
            xs.append(b.points)
            vs.append(np.broadcast_to(np.asarray(b.velocity, np.float32), b.points.shape))
            bid.append(np.full(len(b.points), bi, np.int32))
            mid.append(np.full(len(b.points), self.material_names.index(b.material.name), np.int32))
        x = np.concatenate(xs).astype(np.float32)
        self.n = len(x)
        self.body_id = np.concatenate(bid)
        self.material_id = np.concatenate(mid)
        self.body_names = tuple(b.name for b in scene.bodies)
        # particle volume: the lattice spacing of its body (estimated from its density of points)
        vol = np.zeros(self.n, np.float32)
        for bi, b in enumerate(scene.bodies):
            vol[self.body_id == bi] = b.particle_volume or _particle_volume(b.points, self.dx)
        rho = np.array([mats[i].density for i in self.material_id], np.float32)
        table = {
            "model": np.array([K.MODEL_IDS[m.model] for m in mats], np.int32),
            "mu": np.array([0.0 if m.model == "fluid" else m.mu for m in mats], np.float32),
            "lam": np.array([m.E if m.model == "fluid" else m.lam for m in mats], np.float32),
            "ys": np.array([m.yield_stress if math.isfinite(m.yield_stress) else 1e30 for m in mats], np.float32),
            "alpha": np.array([m.dp_alpha for m in mats], np.float32),
            "visc": np.array([m.viscosity for m in mats], np.float32),
            "fric": np.array([m.friction for m in mats], np.float32),
        }
        d = self.device
        self.p_mass = wp.array(rho * vol, dtype=float, device=d)
        self.p_vol = wp.array(vol, dtype=float, device=d)
        self.p_model = wp.array(table["model"][self.material_id], dtype=int, device=d)
        # the stress of elastic and von Mises material is reversed by hand (adjoints.p2g_adjoint)
        self._other_stress = bool(np.isin(table["model"], [K.MODEL_IDS["drucker_prager"], K.MODEL_IDS["fluid"]]).any())
        grad_fields = ("mu", "lam", "ys", "visc")
        self.p = {k: wp.array(table[k][self.material_id], dtype=float, device=d, requires_grad=k in grad_fields)
                  for k in ("mu", "lam", "ys", "alpha", "visc", "fric")}
        v = np.concatenate(vs).astype(np.float32)
        eye = np.broadcast_to(np.eye(3, dtype=np.float32), (self.n, 3, 3)).copy()
        self._initial = {"x": x, "v": v, "C": np.zeros((self.n, 3, 3), np.float32), "F": eye}
        self.particle_mass = rho * vol

    def _build_shapes(self) -> None:
        self._shapes, self._shape_list = [], []
        for c_idx, c in enumerate(self.colliders):
            for s in c.shapes:
                vol, vlo, vinv = K.shape_volume(s, self.device)
                if s.kind in ("cup", "tray") and s.params[{"cup": 2, "tray": 3}[s.kind]] < 1.5 * self.dx:
                    wall = s.params[{"cup": 2, "tray": 3}[s.kind]]
                    raise ValueError(f"collider {c.name!r}: {s.kind} wall {wall:.4f} m is thinner than 1.5 grid cells "
                                     f"({1.5 * self.dx:.4f} m); material would leak through it: thicken it or refine the grid")
                self._shape_list.append(s)
                self._shapes.append(dict(c=c_idx, xf=K.wp_transform(s.pos, s.quat), kind=K.shape_kind(s),
                                         a=wp.vec4(*s.params), vol=vol, vlo=vlo, vinv=vinv,
                                         friction=float(c.friction), push_out=bool(c.push_out),
                                         stick_depth=self._stick_depth if c.stick else 0.0))
        self._pushers = [s for s in self._shapes if s["push_out"]]

    def _new_state(self, requires_grad: bool) -> DeviceState:
        st = DeviceState(self.n, self.device, requires_grad=requires_grad)
        if self._pushers:  # allocated now: nothing may be allocated inside a CUDA graph capture
            st.stage(len(self._pushers) - 1)
        return st

    def _write_pose_row(self, poses: wp.array, row: int, host: np.ndarray) -> None:
        if self.n_col == 0:
            return
        arr = poses.numpy()
        arr[row, : self.n_col] = _to_wp_pose(host)
        poses.assign(arr)

    # ------------------------------------------------------------------------- one substep
    def _substep(self, src: DeviceState, dst: DeviceState, grid: _Grid, poses, twists, rows, ri: int,
                 acc: _Accum, boxes, tape: wp.Tape | None = None, bounds=None) -> None:
        """One substep. ``rows[ri]``: its (pose row, twist row); ``boxes[twist row]``: per shape, the
        grid-index box it can reach in this action step. ``tape``: the tape recording it, where
        the hand-written reverses go in place of warp's adjoints. ``bounds[pose row]``: the node
        range the particles reach, written here by a grad rollout, read by the backward."""
        cfg, d = self.cfg, self.device
        hand = tape is not None and self.adjoints == "hand"
        grid.clear()
        p = self.p
        if bounds is not None and tape is None:
            wp.launch(K.particle_nodes, dim=self.n, device=d,
                      inputs=[src.x, self.lo, self.inv_dx, *self.grid_shape, rows, ri, bounds])
        wp.launch(p2g, dim=self.n, device=d,
                  inputs=[src.x, src.v, src.C, src.F, self.p_mass, self.p_vol, self.p_model, p["mu"], p["lam"],
                          p["visc"], p["fric"], self.lo, self.inv_dx, cfg.dt, grid.mv, grid.m, grid.mu],
                  record_tape=not hand)
        if hand:
            tape.record_func(lambda: self._p2g_reverse(src, grid), [])
        damp = math.exp(-cfg.damping * cfg.dt)
        gravity = wp.vec3(*cfg.gravity)
        if not self._shapes:
            wp.launch(K.grid_update, dim=self.grid_shape, device=d,
                      inputs=[grid.mv, grid.m, gravity, cfg.dt, damp, cfg.bound, cfg.wall_friction, grid.v[0]])
        last = len(self._shapes) - 1
        for k, s in enumerate(self._shapes):
            # the first pass makes the node velocities itself (v_in unread), the last adds the walls
            v_in = grid.v[k - 1] if k else self._unread_v
            args = [grid.m, grid.mu, v_in, grid.v[k], int(k == 0), grid.mv, gravity, cfg.dt, damp, int(k == last),
                    cfg.bound, cfg.wall_friction, self.lo, self.dx, poses, twists, rows, ri, s["c"], s["xf"],
                    s["kind"], s["a"], s["vol"], s["vlo"], s["vinv"], s["friction"], self._softness,
                    s["stick_depth"], boxes, k, acc.impulse, acc.ang, acc.work]
            if hand:  # two launches: the contact's (warp's) adjoint runs over the reach box only
                free = [grid.m, v_in, *args[4:12], rows, ri, boxes, k, bounds]
                wp.launch(K.collide_free, dim=self._free_dims, device=d, record_tape=False,
                          inputs=[*free[:2], grid.v[k], *free[2:]])
                tape.record_func(lambda free=free, v_out=grid.v[k]: self._free_reverse(free, v_out), [])
                wp.launch(K.contact_mask, dim=self._box_dims[k], device=d, record_tape=False,
                          inputs=[grid.m, self.lo, self.dx, poses, rows, ri, s["c"], s["xf"], s["kind"], s["a"],
                                  s["vol"], s["vlo"], s["vinv"], self._softness, boxes, k, bounds, grid.near[k]])
                wp.launch(K.collide_contact, dim=self._box_dims[k], device=d, inputs=[*args, bounds, grid.near[k]])
            else:
                wp.launch(K.collide, dim=self.grid_shape, device=d, inputs=args)
        # g2p, then one push-out pass per shape; intermediate (x, v) pairs keep the tape exact
        n_sh = len(self._pushers)
        xv = dst.stage(0) if n_sh else (dst.x, dst.v)
        wp.launch(K.g2p, dim=self.n, device=d,
                  inputs=[src.x, src.F, grid.v[-1], self.p_model, p["mu"], p["lam"], p["ys"], p["alpha"], self.lo,
                          self.inv_dx, cfg.dt],
                  outputs=[xv[0], xv[1], dst.C, dst.F], record_tape=not hand)
        if hand:
            g2p_out = xv
            tape.record_func(lambda: self._g2p_reverse(src, dst, grid.v[-1], g2p_out), [])
        for k, sh in enumerate(self._pushers):
            out = dst.stage(k + 1) if k + 1 < n_sh else (dst.x, dst.v)
            wp.launch(K.push_out, dim=self.n, device=d,
                      inputs=[xv[0], xv[1], poses, twists, rows, ri, sh["c"], cfg.dt, sh["xf"], sh["kind"], sh["a"],
                              sh["vol"], sh["vlo"], sh["vinv"], 0.05 * self.dx],
                      outputs=[out[0], out[1]])
            xv = out
        if self.n_col:
            wp.launch(K.integrate_poses, dim=self.n_col, device=d, inputs=[poses, twists, rows, ri, cfg.dt])

    def _p2g_reverse(self, src: DeviceState, grid: _Grid) -> None:
        """p2g's adjoint: the 27-node gather of the grid adjoints, then (warp's) the stress's adjoint
        where a material is neither elastic nor von Mises."""
        p, d = self.p, self.device
        wp.launch(A.p2g_adjoint, dim=self.n, device=d, record_tape=False,
                  inputs=[src.x, src.v, src.C, src.F, self.p_mass, self.p_vol, self.p_model, p["mu"], p["lam"],
                          p["visc"], p["fric"], self.lo, self.inv_dx, self.cfg.dt, grid.mv.grad, grid.m.grad,
                          grid.mu.grad, src.x.grad, src.v.grad, src.C.grad, src.F.grad, p["mu"].grad,
                          p["lam"].grad, self._tau.grad])
        if not self._other_stress:  # p2g_adjoint did the neo-Hookean stress's reverse itself
            return
        wp.launch(A.stress, dim=self.n, device=d, record_tape=False, adjoint=True,
                  inputs=[src.F, src.C, self.p_model, p["mu"], p["lam"], p["visc"]], outputs=[self._tau],
                  adj_inputs=[src.F.grad, src.C.grad, None, p["mu"].grad, p["lam"].grad, p["visc"].grad],
                  adj_outputs=[self._tau.grad])

    def _free_reverse(self, free: list, v_out) -> None:
        """collide_free's adjoint, by hand (adjoints.py); ``free``: its inputs but v_out."""
        grid_m, v_in, first, grid_mv = free[:4]
        wp.launch(A.collide_free_adjoint, dim=self._free_dims, device=self.device, record_tape=False,
                  inputs=[*free, v_out.grad, grid_mv.grad, grid_m.grad, v_in.grad if not first else v_in])

    def _g2p_reverse(self, src: DeviceState, dst: DeviceState, grid_v, out) -> None:
        """g2p's adjoint: the plastic return's (warp's, through its SVD), then the 27-node scatter."""
        p, d, dt = self.p, self.device, self.cfg.dt
        # (its replay rewrites dst.F with the value the forward gave it, read by no later reverse)
        wp.launch(A.plastic, dim=self.n, device=d, record_tape=False, adjoint=True,
                  inputs=[dst.C, src.F, self.p_model, p["mu"], p["lam"], p["ys"], p["alpha"], dt],
                  outputs=[dst.F],
                  adj_inputs=[dst.C.grad, src.F.grad, None, p["mu"].grad, p["lam"].grad, p["ys"].grad, None, dt],
                  adj_outputs=[dst.F.grad])
        wp.launch(A.g2p_adjoint, dim=self.n, device=d, record_tape=False,
                  inputs=[src.x, grid_v, self.lo, self.inv_dx, dt, out[0].grad, out[1].grad, dst.C.grad,
                          src.x.grad, grid_v.grad])

    def _run_substeps(self, n: int, poses, twists, acc: _Accum, boxes, graphs: dict, bounds=None) -> None:
        """``n`` substeps from ``self._states[0]``, the cursor ``self._rows`` moving on one pose row
        each; with CUDA graphs, as one graph captured on first use into the cache ``graphs``."""

        def body():
            st = list(self._states)
            for _ in range(n):
                self._substep(st[0], st[1], self._grid, poses, twists, self._rows, 0, acc, boxes, bounds=bounds)
                wp.launch(K.advance_rows, dim=1, inputs=[self._rows], device=self.device)
                st.reverse()

        key = (n, id(self._states[0]))
        if self.cuda_graphs and key not in graphs:
            graph = self._capture(body)
            if graph is not None:
                graphs[key] = graph
        if key in graphs:
            wp.capture_launch(graphs[key])
        else:
            body()
        if n % 2:
            self._states.reverse()

    def _capture(self, body):
        """Record ``body``'s launches as a CUDA graph (they run when it is launched). Where this
        warp or driver cannot capture, say so once and go on launching kernel by kernel (None)."""
        for module in (K, p2g.module, A):
            wp.load_module(module, device=self.device)
        try:
            wp.capture_begin(self.device, force_module_load=False)
            try:
                body()
            finally:
                graph = wp.capture_end(self.device)
            return graph
        except RuntimeError as e:
            warnings.warn(f"psag.sim: CUDA graph capture failed on {self.device} ({e}); launching kernels one by one")
            self.cuda_graphs = False
            return None

    def _reach_boxes(self, pose_host: np.ndarray, table: np.ndarray) -> np.ndarray:
        """Per shape: the node-index box it can touch during one action step from ``pose_host``.

        Conservative: the shape's bounding sphere, moved by the twist over the step, grown by the
        contact layer and the B-spline reach. Rows: shapes; columns: lo (i, j, k), hi (i, j, k).
        """
        T = self.cfg.step_duration
        margin = 4.0 * self._softness + 2.0 * self.dx
        hi_idx = np.asarray(self.grid_shape) - 1
        out = np.zeros((max(len(self._shapes), 1), 6), np.int32)
        for si, (s, shape) in enumerate(zip(self._shapes, self._shape_list)):
            c = s["c"]
            pos, quat = pose_host[c, :3], pose_host[c, 3:]
            from psag.geometry import quat_to_matrix

            lo, hi = shape.bounds()
            centre, radius = 0.5 * (lo + hi), 0.5 * float(np.max(hi - lo))
            cw = pos + quat_to_matrix(quat) @ centre
            lever = np.linalg.norm(cw - pos) + radius
            sweep = (np.linalg.norm(table[c, :3]) + np.linalg.norm(table[c, 3:]) * lever) * T
            r = radius + sweep + margin
            a = np.floor((cw - r - np.asarray(self.cfg.box_lo)) / self.dx).astype(int)
            b = np.ceil((cw + r - np.asarray(self.cfg.box_lo)) / self.dx).astype(int)
            a, b = np.clip(a, 0, hi_idx), np.clip(b, 0, hi_idx)
            out[si] = np.concatenate([a, b])
        return out

    # ------------------------------------------------------------------------ public API
    def _twist_table(self, twists) -> np.ndarray:
        tw = np.asarray(twists, dtype=np.float64)
        if tw.ndim == 1 and len(self.tool_names) == 1 and tw.shape == (6,):
            tw = tw[None]
        if tw.shape != (len(self.tool_names), 6):
            raise ValueError(f"twists: expected shape ({len(self.tool_names)}, 6) for tools {self.tool_names}, "
                             f"got {tw.shape}")
        if not np.all(np.isfinite(tw)):
            bad = [self.tool_names[i] for i in np.where(~np.isfinite(tw).all(1))[0]]
            raise ValueError(f"twists: non-finite twist for tool(s) {bad}")
        full = np.zeros((max(self.n_col, 1), 6), np.float32)
        full[self._tool_cols] = tw
        return full

    def step(self, twists=None) -> StepResult:
        """Advance one action step, each tool moving with its twist (n_tools, 6)."""
        if twists is None:
            twists = np.zeros((len(self.tool_names), 6))
        table = self._twist_table(twists)
        self._twists.assign(table[None])
        self._acc.zero()
        S = self.cfg.substeps
        self._boxes.assign(self._reach_boxes(self._pose_host, table)[None])
        self._rows.assign(np.array([[0, 0]], np.int32))
        self._run_substeps(S, self._poses, self._twists, self._acc, self._boxes, self._graphs)
        self._finish_step(table)
        poses = self._poses.numpy()
        self._pose_host = _from_wp_pose(poses[S, : self.n_col])
        poses[0] = poses[S]
        self._poses.assign(poses)
        return self._step_result(self._acc)

    def _step_result(self, acc: _Accum) -> StepResult:
        T = self.cfg.step_duration
        imp = acc.impulse.numpy()[: self.n_col]
        ang = acc.ang.numpy()[: self.n_col]
        return StepResult(np.concatenate([imp, ang], 1).astype(np.float64) / T, acc.work.numpy()[: self.n_col].astype(np.float64))

    def _finish_step(self, twist_table: np.ndarray) -> None:
        state = self._states[0]
        self._health.zero_()
        wp.launch(K.state_health, dim=self.n, inputs=[state.x, state.v, self._health], device=self.device)
        vmax, n_bad = self._health.numpy()
        self.time += self.cfg.step_duration
        self.steps_done += 1
        if n_bad > 0 or vmax * self.cfg.dt > self.dx:
            raise SimulationDiverged(self.steps_done - 1, self.time, diagnose(self, twist_table, vmax, int(n_bad)))

    def state(self) -> ParticleState:
        h = self._states[0].to_host()
        return ParticleState(h["x"], h["v"], h["C"], h["F"], self.body_id, self.material_id, self.body_names,
                             tuple(self.material_names))

    def tool_pose(self, name: str) -> tuple[np.ndarray, np.ndarray]:
        i = self._collider_index(name)
        return self._pose_host[i, :3].copy(), self._pose_host[i, 3:].copy()

    def set_tool_pose(self, name: str, pos, quat) -> None:
        """Place a tool (co-simulation: the plant owns the pose). Static obstacles never move."""
        i = self._collider_index(name)
        if not self.colliders[i].kinematic:
            raise ValueError(f"collider {name!r} is a static obstacle and cannot be moved")
        q = np.asarray(quat, np.float64)
        if q.shape != (4,) or not np.all(np.isfinite(q)) or np.linalg.norm(q) < 1e-9:
            raise ValueError(f"set_tool_pose({name!r}): quaternion {quat} is not a rotation")
        p = np.asarray(pos, np.float64)
        if p.shape != (3,) or not np.all(np.isfinite(p)):
            raise ValueError(f"set_tool_pose({name!r}): position {pos} is not a finite 3-vector")
        self._pose_host[i] = np.concatenate([p, q / np.linalg.norm(q)])
        self._write_pose_row(self._poses, 0, self._pose_host)

    def snapshot(self) -> dict:
        """Where the simulation stands (particle state, tool poses, clock), for :meth:`restore`:
        trajectory optimization starts every iteration of a segment from the same state."""
        return {"state": self._states[0].to_host(), "poses": self._pose_host.copy(), "time": self.time,
                "steps_done": self.steps_done}

    def restore(self, snap: dict) -> None:
        """Go back to a :meth:`snapshot` of this simulator."""
        if snap["state"]["x"].shape != (self.n, 3) or snap["poses"].shape != self._pose_host.shape:
            raise ValueError("restore: the snapshot is of another scene")
        self._states[0].load(snap["state"])
        self._pose_host = snap["poses"].copy()
        self._write_pose_row(self._poses, 0, self._pose_host)
        self.time, self.steps_done = snap["time"], snap["steps_done"]

    def _collider_index(self, name: str) -> int:
        if name not in self.collider_names:
            raise KeyError(f"no collider named {name!r}; colliders: {self.collider_names}")
        return self.collider_names.index(name)

    # ------------------------------------------------------------------------ rollouts
    def rollout(self, twists, grad: bool = False, record=None, segment: int = 32, progress: bool = False,
                keep_in_memory: int = 64) -> Rollout:
        """Run T action steps with twists (T, n_tools, 6).

        ``record``: action steps whose end state is returned (default: the last). With
        ``grad=True`` the rollout keeps what :meth:`backward` needs: the particle state every
        ``segment`` substeps (host memory) and the twist and pose histories; the backward pass
        re-simulates one segment at a time, so memory does not grow with the substep count:
        past ``keep_in_memory`` checkpoints, the rest go to a temporary folder on disk.
        """
        tw = np.asarray(twists, np.float64)
        if tw.ndim != 3:
            raise ValueError(f"rollout: twists must have shape (T, n_tools, 6), got {tw.shape}")
        T, S = len(tw), self.cfg.substeps
        record = sorted({T - 1} if record is None else {int(k) for k in record})
        if record and (record[0] < 0 or record[-1] >= T):
            raise ValueError(f"rollout: record steps must lie in [0, {T - 1}], got {record}")
        table = np.stack([self._twist_table(t) for t in tw]) if T else np.zeros((0, max(self.n_col, 1), 6))
        wrench = np.zeros((T, self.n_col, 6))
        work = np.zeros((T, self.n_col))
        poses_out = np.zeros((T + 1, self.n_col, 7))
        poses_out[0] = self._pose_host
        states: dict[int, ParticleState] = {}
        bar = _progress(T, progress)
        if not grad:
            for k in range(T):
                r = self.step(tw[k])
                wrench[k], work[k], poses_out[k + 1] = r.wrench, r.work, self._pose_host
                if k in record:
                    states[k] = self.state()
                bar.update(1)
            bar.close()
            return Rollout(wrench, work, poses_out, states)

        d = self.device
        N = T * S
        twists_wp = wp.array(table, dtype=wp.spatial_vector, device=d, requires_grad=True)
        poses_wp = wp.zeros((N + 1, max(self.n_col, 1)), dtype=wp.transform, device=d, requires_grad=True)
        self._write_pose_row(poses_wp, 0, self._pose_host)
        checkpoints = _Checkpoints(keep_in_memory)
        checkpoints[0] = self._states[0].to_host()
        # reach boxes per action step, written as the steps come and kept for the backward
        boxes_wp = wp.zeros((max(T, 1), *self._boxes.shape[1:]), dtype=int, device=d)
        boxes_host = np.zeros(boxes_wp.shape, np.int32)
        # per substep, the node range the particles reach (the backward's free grid pass runs there)
        bounds_wp = wp.array(np.tile(np.array([*self.grid_shape, -1, -1, -1], np.int32), (max(N, 1), 1)),
                             dtype=int, device=d)
        graphs = {}  # this rollout's pose, twist and box arrays are captured
        for k in range(T):
            self._acc.zero()
            boxes_host[k] = self._reach_boxes(self._pose_host, table[k])
            self._boxes.assign(boxes_host[k][None])
            wp.copy(boxes_wp, self._boxes, dest_offset=k * self._boxes.size, count=self._boxes.size)
            self._rows.assign(np.array([[k * S, k]], np.int32))
            s = 0
            while s < S:  # runs of substeps up to the next checkpoint or the end of the step
                n = min(S - s, segment - (k * S + s) % segment)
                self._run_substeps(n, poses_wp, twists_wp, self._acc, boxes_wp, graphs, bounds_wp)
                s += n
                g = k * S + s
                if g % segment == 0 and g < N:
                    checkpoints[g] = self._states[0].to_host()
            self._finish_step(table[k])
            r = self._step_result(self._acc)
            wrench[k], work[k] = r.wrench, r.work
            self._pose_host = _from_wp_pose(poses_wp.numpy()[(k + 1) * S, : self.n_col])
            poses_out[k + 1] = self._pose_host
            if k in record:
                states[k] = self.state()
            bar.update(1)
        bar.close()
        self._write_pose_row(self._poses, 0, self._pose_host)
        tape = dict(twists=twists_wp, poses=poses_wp, checkpoints=checkpoints, segment=segment, T=T,
                    record=record, boxes=boxes_wp, bounds=bounds_wp,
                    dims=_launch_dims(bounds_wp.numpy()[:N], boxes_host, S, self.grid_shape))
        return Rollout(wrench, work, poses_out, states, grad=True, _tape=tape)

    def backward(self, rollout: Rollout, state_grads: dict[int, dict[str, np.ndarray]],
                 twist_grads: np.ndarray | None = None, progress: bool = False) -> Gradients:
        """Gradients of a loss L given dL/d(state after action step k) for recorded steps k.

        ``state_grads[k]`` maps state fields ("x", "v", "C", "F") to dL/d field. Returns dL/d
        twists, the tools' initial poses, the material parameters and the initial state.
        """
        if not rollout.grad:
            raise ValueError("backward: the rollout was run without grad=True")
        t = rollout._tape
        for k in state_grads:
            if k not in t["record"]:
                raise ValueError(f"backward: a gradient for step {k} was given, but only steps {t['record']} were recorded")
        d, S, L, T = self.device, self.cfg.substeps, t["segment"], t["T"]
        N = T * S
        injections = {(k + 1) * S: g for k, g in state_grads.items()}
        twists_wp, poses_wp = t["twists"], t["poses"]
        twists_wp.grad.zero_()
        poses_wp.grad.zero_()
        for a in self.p.values():
            if a.grad is not None:
                a.grad.zero_()
        states = [self._new_state(True) for _ in range(min(L, N) + 1)]
        # p2g's stress for the reverse, and in its .grad dL/dtau. Each adjoint launch passes an
        # output's adjoint as that output's own .grad: warp 1.0.x reads that, not adj_outputs.
        self._tau = wp.zeros(self.n, dtype=wp.mat33, device=d, requires_grad=True)
        grids = [_Grid(self.grid_shape, self._n_stages, d, True) for _ in range(min(L, N))]
        discard = _Accum(self.n_col, d)
        boxes = t["boxes"]  # (T, shapes, 6), from the rollout
        (self._free_dims, self._box_dims), bounds = t["dims"], t["bounds"]  # the grid passes' launches
        rows = wp.zeros((min(L, N), 2), dtype=int, device=d)  # segment substep i: (pose row, twist row)
        graphs = {}  # segment length -> (forward graph, backward graph, tape) on CUDA
        # dL/d(the state a segment starts from), handed to the segment before it on the device (on
        # CUDA a round trip through the host cost more than the segment's kernels at 128^3)
        starts = list(range(0, N, L))
        carry = DeviceState(self.n, d, requires_grad=True) if len(starts) > 1 else None
        first = True
        bar = _progress(len(starts), progress)
        for s0 in reversed(starts):
            s1 = min(s0 + L, N)
            n = s1 - s0
            states[0].load(t["checkpoints"][s0])
            g = np.arange(s0, s0 + len(rows))
            rows.assign(np.stack([g, np.minimum(g // S, T - 1)], 1).astype(np.int32))

            def forward():
                for st in states:
                    st.zero_grad()
                for gr in grids:
                    gr.zero_grad()
                for i in range(n):
                    self._substep(states[i], states[i + 1], grids[i], poses_wp, twists_wp, rows, i, discard, boxes,
                                  tape, bounds)

            # the tape is dropped after each segment, not reset: reset() would zero the accumulated
            # parameter gradients; on CUDA it stays with the graphs that replay it
            if self.cuda_graphs and n not in graphs:
                tape = wp.Tape()
                with tape:
                    fwd_graph = self._capture(forward)
                bwd_graph = self._capture(tape.backward) if fwd_graph is not None else None
                if bwd_graph is not None:
                    graphs[n] = (fwd_graph, bwd_graph, tape)
            if n in graphs:
                wp.capture_launch(graphs[n][0])
            else:
                tape = wp.Tape()
                with tape:
                    forward()
            if not first:  # the forward zeroed states[n]'s adjoints: a copy adds the carry
                states[n].copy_grads_from(carry)
            for g_idx, grads in injections.items():
                if s0 < g_idx <= s1:
                    states[g_idx - s0].add_grads(grads)
            if n in graphs:
                wp.capture_launch(graphs[n][1])
            else:
                tape.backward()
                del tape
            if s0 > 0:
                carry.copy_grads_from(states[0])
            first = False
            bar.update(1)
        bar.close()
        return self._gather_gradients(rollout, states[0].grads_to_host())

    def _gather_gradients(self, rollout: Rollout, initial_state: dict) -> Gradients:
        t = rollout._tape
        tg = t["twists"].grad.numpy()[:, self._tool_cols, :].astype(np.float64)
        pg = t["poses"].grad.numpy()[0]
        initial_pose = {}
        for i, c in enumerate(self.colliders):
            p = pg[i]  # warp transform: position, quaternion x-y-z-w
            initial_pose[c.name] = np.array([p[0], p[1], p[2], p[6], p[3], p[4], p[5]], np.float64)
        mu_g, lam_g, ys_g, visc_g = (self.p[k].grad.numpy().astype(np.float64) for k in ("mu", "lam", "ys", "visc"))
        material = {}
        for mi, m in enumerate(self.scene.materials):
            sel = self.material_id == mi
            if m.model == "fluid":
                dE = lam_g[sel].sum()
            else:
                dmu, dlam = 1.0 / (2.0 * (1.0 + m.nu)), m.nu / ((1.0 + m.nu) * (1.0 - 2.0 * m.nu))
                dE = dmu * mu_g[sel].sum() + dlam * lam_g[sel].sum()
            material[m.name] = {"E": float(dE), "yield_stress": float(ys_g[sel].sum()),
                                "viscosity": float(visc_g[sel].sum())}
        bad = [name for name, arr in [("twists", tg), ("initial poses", pg)] if not np.all(np.isfinite(arr))]
        bad += [f"{m}.{k}" for m, d in material.items() for k, val in d.items() if not math.isfinite(val)]
        if bad:
            raise FloatingPointError(f"backward: non-finite gradient of {', '.join(bad)}; the rollout passed through a "
                                     f"state where the loss is not differentiable")
        return Gradients(tg, initial_pose, material, initial_state)


def _particle_volume(points: np.ndarray, dx: float) -> float:
    """Volume per particle from the nearest-neighbour spacing of a lattice-filled body."""
    from scipy.spatial import cKDTree

    if len(points) < 2:
        return (0.5 * dx) ** 3
    sample = points[np.random.default_rng(0).choice(len(points), min(len(points), 2000), replace=False)]
    dist, _ = cKDTree(points).query(sample, k=2)
    spacing = float(np.median(dist[:, 1]))
    return spacing ** 3


def _launch_dims(bounds: np.ndarray, boxes: np.ndarray, substeps: int, grid_shape) -> tuple[tuple, list[tuple]]:
    """Launch sizes of the backward's grid passes that fit every substep: collide_free's, over the
    particles' node range (``bounds`` per substep, kernels.bounds_node's margin added), and per
    shape collide_contact's, over that range cut by the shape's reach box (``boxes`` per step)."""
    if len(bounds) == 0:
        return (1, 1, 1), [(1, 1, 1)] * boxes.shape[1]
    m = int(K.BOUNDS_MARGIN)
    lo = np.maximum(bounds[:, :3] - m, 0)
    hi = np.minimum(bounds[:, 3:] + m, np.asarray(grid_shape) - 1)
    dims = lambda a, b: tuple(int(e) for e in np.maximum(b - a + 1, 1).max(0))
    step = np.arange(len(bounds)) // substeps
    return dims(lo, hi), [dims(np.maximum(lo, boxes[step, k, :3]), np.minimum(hi, boxes[step, k, 3:]))
                          for k in range(boxes.shape[1])]


def _to_wp_pose(host: np.ndarray) -> np.ndarray:
    """(n, 7) position + quaternion w-x-y-z -> warp transform rows (position, quaternion x-y-z-w)."""
    out = np.zeros((len(host), 7), np.float32)
    out[:, :3] = host[:, :3]
    out[:, 3:6] = host[:, 4:7]
    out[:, 6] = host[:, 3]
    return out


def _from_wp_pose(rows: np.ndarray) -> np.ndarray:
    rows = np.asarray(rows, np.float64).reshape(-1, 7)
    out = np.zeros_like(rows)
    out[:, :3] = rows[:, :3]
    out[:, 3] = rows[:, 6]
    out[:, 4:7] = rows[:, 3:6]
    return out


class _Checkpoints:
    """Particle states at segment starts: the first ``keep`` in memory, later ones in .npz files
    of a temporary folder (removed with the rollout), so a long rollout's memory stays flat."""

    def __init__(self, keep: int):
        self.keep, self._mem, self._dir = keep, {}, None

    def __setitem__(self, substep: int, state: dict) -> None:
        if len(self._mem) < self.keep:
            self._mem[substep] = state
            return
        if self._dir is None:
            import tempfile

            self._dir = tempfile.TemporaryDirectory(prefix="psag-mpm-checkpoints-")
        np.savez(f"{self._dir.name}/{substep}.npz", **state)

    def __getitem__(self, substep: int) -> dict:
        if substep in self._mem:
            return self._mem[substep]
        with np.load(f"{self._dir.name}/{substep}.npz") as f:
            return {k: f[k] for k in f.files}

    def __len__(self) -> int:
        return len(self._mem) + (len(os.listdir(self._dir.name)) if self._dir else 0)


class _NoBar:
    def update(self, n=1):
        pass

    def close(self):
        pass


def _progress(total: int, enabled: bool):
    if not enabled:
        return _NoBar()
    from tqdm import tqdm

    return tqdm(total=total, desc="mpm", unit="step", leave=False)
