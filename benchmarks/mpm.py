"""Throughput and memory of the differentiable MLS-MPM engine (psag.sim), against a Taichi peer.

Scene (every size): a 0.18 x 0.18 x 0.09 m block of elastoplastic dough (neo-Hookean + von Mises
return, material("dough")) resting on the floor of a 0.5 m box, gravity on, pressed and slid by a
kinematic box tool (0.12 x 0.12 x 0.06 m, grid contact only: push_out=False). The tool follows a
closed cycle of 40 action steps (press down, slide +x, lift, slide back; 0.2 m/s), so rollouts of
any length stay bounded. dt = 2e-4 s, 25 substeps per action step, 8 particles per cell.

Sizes (grid cells along the box, particles): twin 32^3 (~6k), 48 48^3 (~20k), 96 96^3 (~166k),
128 128^3 (~390k).

What is printed, in particle-substeps per second (particles x substeps / wall seconds):
  engine fwd      Simulator.rollout(twists)                         (grad=False)
  engine fwd+bwd  Simulator.rollout(twists, grad=True) + backward()  (checkpointed, segment 32),
                  with the hand-written adjoints of p2g and g2p, and (same run, the reference)
                  Simulator(adjoints="warp"): warp's generated adjoints of every kernel
  peer fwd        a plain Taichi MLS-MPM of the same scene written below (same grid, particles, dt,
                  neo-Hookean + von Mises return on the Hencky strain, a box collider with Coulomb
                  friction, walls): forward only; each (size, arch, threads) in its own process
  memory          peak memory of rollout(grad=True) + backward() against the rollout length, each
                  length in its own process: VmHWM (host) and, on CUDA, the device memory in use
                  (warp's memory pool held at its high-water mark, and nvidia-smi sampled meanwhile)

    .venv/bin/pip install taichi==1.7.4            # benchmark only, not a project requirement
    .venv/bin/python benchmarks/mpm.py --devices cpu --sizes twin,48 --peer cpu \\
        --memory cpu:twin:1000,5000,10000 --json reports/bench/mpm_cpu.json
    # GPU machine (wheels from scripts/gpu_wheels.sh on PYTHONPATH):
    python3 benchmarks/mpm.py --devices cuda:0 --sizes twin,48,96,128 --peer cuda,cpu \\
        --memory cuda:0:48:1000,5000,10000 --json $OUT/mpm_gpu.json
"""
import argparse
import json
import os
import platform
import subprocess
import sys
import tempfile
import threading
import time

import numpy as np

# the repository root goes last, so a PYTHONPATH copy of psag (if any) takes precedence
ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
if ROOT not in sys.path:
    sys.path.append(ROOT)

SIZES = {"twin": 32, "48": 48, "96": 96, "128": 128}
BOX = 0.5
DT = 2e-4
SUBSTEPS = 25
BLOCK_HALF = (0.09, 0.09, 0.045)
TOOL_HALF = (0.06, 0.06, 0.03)
TOOL_SPEED = 0.2  # m/s
CYCLE = 40  # action steps per press-slide-lift-return cycle
SEGMENT = 32
TOOL_FRICTION = 0.5
H100_BW = 3.0e12  # B/s, the round figure used for the bound (H100 SXM HBM3: 3.35e12)


# ------------------------------------------------------------------------------------------ scene
def twist_schedule(T: int) -> np.ndarray:
    """(T, 1, 6): press down, slide +x, lift, slide back; 10 action steps each."""
    tw = np.zeros((T, 1, 6))
    for k in range(T):
        phase = (k % CYCLE) // (CYCLE // 4)
        tw[k, 0, :3] = [(0, 0, -1), (1, 0, 0), (0, 0, 1), (-1, 0, 0)][phase]
    tw[:, 0, :3] *= TOOL_SPEED
    return tw


def scene_geometry(res: int) -> dict:
    dx = BOX / res
    bound = 3
    z0 = bound * dx + 0.25 * dx  # the block rests on the floor's wall layer
    center = (0.25, 0.25, z0 + BLOCK_HALF[2])
    top = z0 + 2 * BLOCK_HALF[2]
    tool = (0.22, 0.25, top + TOOL_HALF[2] - 0.25 * dx)  # a quarter cell into the block: contact at once
    return dict(res=res, dx=dx, bound=bound, center=center, tool=tool)


def dough_material():
    """material("dough") from psag/sim/materials.py, loaded alone (the peer needs no warp)."""
    import importlib.util

    try:
        import psag.sim.materials as M
    except ImportError:  # no warp here: load the file by itself (it imports only the standard library)
        spec = importlib.util.spec_from_file_location("_psag_materials", os.path.join(ROOT, "psag", "sim", "materials.py"))
        M = importlib.util.module_from_spec(spec)
        sys.modules[spec.name] = M
        spec.loader.exec_module(M)
    return M.material("dough")


def block_points(res: int) -> np.ndarray:
    """The block's particles: ParticleBody.fill's jittered lattice (spacing dx/2, jitter 0.25, seed 0)
    inside the box, computed with numpy so the peer's process needs no warp."""
    g = scene_geometry(res)
    spacing = g["dx"] / 2
    half = np.asarray(BLOCK_HALF)
    axes = [np.arange(-half[a] + 0.5 * spacing, half[a], spacing) for a in range(3)]
    grid = np.stack(np.meshgrid(*axes, indexing="ij"), -1).reshape(-1, 3)
    grid = grid + np.random.default_rng(0).uniform(-0.25, 0.25, grid.shape) * spacing
    inside = np.all(np.abs(grid) < half, axis=1)
    return (grid[inside] + np.asarray(g["center"])).astype(np.float32)


def make_scene(res: int):
    import psag.sim as sim

    g = scene_geometry(res)
    cfg = sim.SimConfig(box_lo=(0, 0, 0), box_hi=(BOX, BOX, BOX), res=res, dt=DT, substeps=SUBSTEPS,
                        bound=g["bound"], wall_friction=0.5)
    dough = sim.ParticleBody("dough", sim.material("dough"), block_points(res), particle_volume=(g["dx"] / 2) ** 3)
    tool = sim.Collider("tool", [sim.Shape.box(TOOL_HALF)], pos=g["tool"], friction=TOOL_FRICTION, push_out=False)
    return sim.Scene(cfg, [dough], [tool])


# ------------------------------------------------------------------------------------------ engine
def _sync(device: str) -> None:
    import warp as wp

    wp.synchronize_device(device)


def _fwd(scene, device, T, graphs=None):
    import psag.sim as sim

    s = sim.Simulator(scene, device=device, cuda_graphs=graphs)
    _sync(device)
    t0, c0 = time.perf_counter(), time.process_time()
    r = s.rollout(twist_schedule(T))
    _sync(device)
    return time.perf_counter() - t0, s.n, r.states[T - 1].x, time.process_time() - c0, s.cuda_graphs


def _fwd_bwd(scene, device, T, graphs=None, adjoints="hand"):
    import psag.sim as sim

    s = sim.Simulator(scene, device=device, cuda_graphs=graphs, adjoints=adjoints)
    w = np.random.default_rng(0).normal(size=(s.n, 3)).astype(np.float32)
    _sync(device)
    t0, c0 = time.perf_counter(), time.process_time()
    r = s.rollout(twist_schedule(T), grad=True, segment=SEGMENT)
    _sync(device)
    t1 = time.perf_counter()
    g = s.backward(r, {T - 1: {"x": w}})
    _sync(device)
    t2 = time.perf_counter()
    finite = bool(np.isfinite(g.twists).all() and np.isfinite(g.initial_state["x"]).all())
    return t1 - t0, t2 - t1, finite, float(np.abs(g.twists).max()), time.process_time() - c0, g.twists


def bench_engine(size: str, device: str, substeps: int, repeat: int, warp_adjoints: bool = True,
                 plain_launches: bool = False) -> dict:
    res = SIZES[size]
    scene = make_scene(res)
    T = max(1, substeps // SUBSTEPS)
    N = T * SUBSTEPS
    t0 = time.perf_counter()
    _fwd_bwd(scene, device, 1)  # compile forward and adjoint kernels (cached on disk afterwards)
    if warp_adjoints:
        _fwd_bwd(scene, device, 1, adjoints="warp")
    warm = time.perf_counter() - t0
    fwd, fb, cpu = [], [], []
    load0 = os.getloadavg()[0]
    for _ in range(repeat):
        t, n, x, c, graphs = _fwd(scene, device, T)
        fwd.append(t)
        cpu.append(c)
    for _ in range(repeat):
        fb.append(_fwd_bwd(scene, device, T))
    tf = min(fwd)
    best = min(fb, key=lambda r: r[0] + r[1])
    tfb = best[0] + best[1]
    out = dict(size=size, res=res, grid=list(scene.config.grid_shape), particles=n, device=device, substeps=N,
               warmup_s=round(warm, 2), fwd_s=round(tf, 4), fwd_all_s=[round(v, 4) for v in fwd],
               fwd_rate=n * N / tf, fwd_us_per_substep=1e6 * tf / N,
               grad_rollout_s=round(best[0], 4), backward_s=round(best[1], 4), fb_s=round(tfb, 4),
               fb_all_s=[round(r[0] + r[1], 4) for r in fb], fb_rate=n * N / tfb, fb_over_fwd=tfb / tf,
               grads_finite=best[2], max_abs_twist_grad=best[3], final_mean_x=[float(v) for v in x.mean(0)],
               fwd_cpu_s=round(cpu[int(np.argmin(fwd))], 4), fb_cpu_s=round(best[4], 4),
               loadavg=[round(load0, 2), round(os.getloadavg()[0], 2)])
    out.update(bandwidth_model(scene, n))
    if warp_adjoints:  # the reference: warp's generated adjoints of every kernel, same run
        ref = [_fwd_bwd(scene, device, T, adjoints="warp") for _ in range(repeat)]
        rb = min(ref, key=lambda r: r[0] + r[1])
        gscale = float(np.abs(rb[5]).max()) or 1.0
        out.update(warp_adj_fb_s=round(rb[0] + rb[1], 4), warp_adj_backward_s=round(rb[1], 4),
                   warp_adj_fb_cpu_s=round(rb[4], 4), warp_adj_fb_over_fwd=(rb[0] + rb[1]) / tf,
                   hand_vs_warp_twist_grad_rel=float(np.abs(best[5] - rb[5]).max() / gscale))
    if device != "cpu":
        out["fwd_over_bw_bound"] = out["bw_bound_rate"] / out["fwd_rate"]
        out["cuda_graphs"] = graphs  # False where the capture failed and the engine fell back
        if plain_launches:
            out.update(_without_graphs(scene, device, T, repeat, x, best[5]))
    return out


def _without_graphs(scene, device, T, repeat, x_graphs, twist_grad_graphs) -> dict:
    """The same rollouts launched kernel by kernel from Python (the reference for the graphs),
    and how far their results are from the graph replays'."""
    fwd = [_fwd(scene, device, T, graphs=False) for _ in range(repeat)]
    fb = [_fwd_bwd(scene, device, T, graphs=False) for _ in range(repeat)]
    tf = min(r[0] for r in fwd)
    best = min(fb, key=lambda r: r[0] + r[1])
    n, N = fwd[0][1], T * SUBSTEPS
    gscale = float(np.abs(best[5]).max()) or 1.0
    return dict(nograph_fwd_s=round(tf, 4), nograph_fwd_rate=n * N / tf, nograph_fb_s=round(best[0] + best[1], 4),
                nograph_fb_rate=n * N / (best[0] + best[1]),
                graphs_vs_nograph_max_dx=float(np.abs(np.asarray(x_graphs) - np.asarray(fwd[0][2])).max()),
                graphs_vs_nograph_twist_grad_rel=float(np.abs(twist_grad_graphs - best[5]).max() / gscale))


def bandwidth_model(scene, n: int) -> dict:
    """Bytes one particle-substep of the forward must move (float32), per the kernels in psag/sim.

    particle: p2g reads x, v, C, F + 7 per-particle scalars (124 B); g2p reads x, F + 5 scalars
    (68 B) and writes x, v, C, F (96 B).  scatter: 27 nodes x (mv, m, mu) atomic read+write
    (1080 B); gather: 27 nodes x v (324 B).  grid: per node of the whole box, clear (20 B),
    grid_update (28 B), one collider pass (32 B), walls (24 B) = 104 B, spread over the particles.
    'compulsory': each touched node's scatter/gather traffic counted once (52 B per touched node)
    instead of 27 times per particle, as a cache-perfect code would move it.
    """
    nodes = int(np.prod(scene.config.grid_shape))
    x = np.concatenate([b.points for b in scene.bodies])
    xg = (x - np.asarray(scene.config.box_lo)) / scene.config.dx
    base = np.clip((xg - 0.5).astype(int), 0, np.asarray(scene.config.grid_shape) - 3)
    off = np.stack(np.meshgrid(range(3), range(3), range(3), indexing="ij"), -1).reshape(-1, 3)
    touched = len(np.unique((base[:, None, :] + off[None]).reshape(-1, 3), axis=0))
    particle = 124 + 68 + 96
    grid = 104 * nodes / n
    every = particle + 27 * 40 + 27 * 12 + grid
    compulsory = particle + grid + 52 * touched / n
    return dict(nodes=nodes, touched_nodes=touched, bytes_every_access=round(every, 1),
                bytes_compulsory=round(compulsory, 1), bw_bound_rate=H100_BW / compulsory,
                bw_bound_rate_every_access=H100_BW / every)


# ------------------------------------------------------------------------------------- profile
def profile_kernels(size: str, device: str, T: int = 2, repeat: int = 1) -> dict:
    """Seconds per kernel (wp.launch wrapped) in a forward rollout and in rollout(grad=True) +
    backward(); 'adjoint' launches are those the tape replays. CPU time on the CPU (launches are
    synchronous there); on CUDA wall time with a synchronize after each launch, plain launches
    (no graphs), so each kernel's time includes its launch. ``repeat`` > 1: each mode runs that
    often and a kernel's time is the median of its launches times their count (robust to the
    spikes of a loaded machine); the total is the fastest run."""
    import warp as wp

    import psag.sim as sim

    scene = make_scene(SIZES[size])
    _fwd_bwd(scene, device, 1, graphs=False)
    acc = {}
    real = wp.launch
    clock = time.process_time if device == "cpu" else time.perf_counter

    def timed(kernel, *args, **kw):
        if device != "cpu":
            wp.synchronize_device(device)
        c0 = clock()
        out = real(kernel, *args, **kw)
        if device != "cpu":
            wp.synchronize_device(device)
        key = (kernel.key, "adjoint" if kw.get("adjoint") else "forward")
        acc.setdefault(key, []).append(clock() - c0)
        return out

    _fwd_bwd(scene, device, 1, graphs=False, adjoints="warp")
    res = {}
    for mode in ("fwd", "fwd+bwd", "fwd+bwd warp adjoints"):
        acc.clear()
        totals = []
        for _ in range(repeat):
            s = sim.Simulator(scene, device=device, cuda_graphs=False, adjoints="warp" if "warp" in mode else "hand")
            wp.launch = timed
            try:
                c0 = clock()
                if mode == "fwd":
                    s.rollout(twist_schedule(T))
                else:
                    r = s.rollout(twist_schedule(T), grad=True, segment=SEGMENT)
                    s.backward(r, {T - 1: {"x": np.ones((s.n, 3), np.float32)}})
                if device != "cpu":
                    wp.synchronize_device(device)
                totals.append(clock() - c0)
            finally:
                wp.launch = real
        N = T * SUBSTEPS
        per_run = {k: float(np.median(v)) * len(v) / repeat if repeat > 1 else sum(v) for k, v in acc.items()}
        res[mode] = dict(total_ms_per_substep=1e3 * min(totals) / N,
                         kernels_ms_per_substep={f"{k}/{m}": round(1e3 * v / N, 3) for (k, m), v in
                                                 sorted(per_run.items(), key=lambda kv: -kv[1])},
                         other_ms_per_substep=1e3 * (min(totals) - sum(per_run.values())) / N)
    return dict(size=size, device=device, particles=s.n, repeat=repeat, **res)


# ------------------------------------------------------------------------------ rolled-loop check
def unroll_child(device: str, max_unroll: int, substeps: int, out_file: str) -> dict:
    """Gradients of one short rollout (twin, ``substeps`` substeps in one action step) with the
    p2g kernel compiled at ``max_unroll``: 1 (psag/sim's setting, node loops rolled) or 16 (unrolled)."""
    import warp as wp

    import psag.sim as sim
    import psag.sim.p2g as P
    from psag.sim.init import ensure_warp

    ensure_warp()
    wp.set_module_options({"max_unroll": max_unroll}, module=P)
    global SUBSTEPS
    SUBSTEPS = substeps
    scene = make_scene(SIZES["twin"])
    s = sim.Simulator(scene, device=device)
    rng = np.random.default_rng(0)
    loss = {f: rng.normal(size=(s.n, 3) if f in "xv" else (s.n, 3, 3)).astype(np.float32) for f in "xvCF"}
    r = s.rollout(twist_schedule(1), grad=True, segment=SEGMENT)
    g = s.backward(r, {0: loss})  # a loss on every field, so that every accumulated sum is differentiated
    np.savez(out_file, twists=g.twists, x0=g.initial_state["x"], F0=g.initial_state["F"],
             E=np.float64(g.material["dough"]["E"]), x=r.states[0].x)
    return dict(device=device, max_unroll=max_unroll, substeps=substeps, file=out_file)


def unroll_check(device: str, substeps: int, timeout: float) -> dict:
    """Rolled against unrolled node loops: the largest difference of each gradient, relative to
    its largest magnitude (0 where the two compilations agree exactly)."""
    tmp = tempfile.mkdtemp(prefix="mpm_unroll_")
    files = {}
    for mu in (1, 16):
        files[mu] = os.path.join(tmp, f"u{mu}.npz")
        r = run_child(["unroll", device, str(mu), str(substeps), files[mu]], timeout=timeout)
        if "error" in r:
            return dict(device=device, substeps=substeps, error=r["error"])
    a, b = np.load(files[1]), np.load(files[16])
    rel = {k: float(np.abs(a[k] - b[k]).max() / (np.abs(b[k]).max() or 1.0)) for k in a.files}
    return dict(device=device, substeps=substeps, rel_diff=rel)


# --------------------------------------------------------------------------------- memory children
def mem_child(device: str, size: str, substeps: int) -> dict:
    import warp as wp

    import psag.sim as sim
    from psag.sim.init import ensure_warp

    ensure_warp()
    if device != "cpu":
        # keep freed blocks in warp's pool: its reserved size is then the high-water mark
        try:
            wp.set_mempool_release_threshold(device, 1 << 40)
        except Exception:
            pass
        free0 = wp.get_device(device).free_memory
    scene = make_scene(SIZES[size])
    T = max(1, substeps // SUBSTEPS)
    s = sim.Simulator(scene, device=device)
    w = np.random.default_rng(0).normal(size=(s.n, 3)).astype(np.float32)
    t0 = time.perf_counter()
    r = s.rollout(twist_schedule(T), grad=True, segment=SEGMENT)
    _sync(device)
    t1 = time.perf_counter()
    ck = _checkpoint_sizes(r._tape["checkpoints"])
    g = s.backward(r, {T - 1: {"x": w}})
    _sync(device)
    t2 = time.perf_counter()
    status = open("/proc/self/status").read()
    kb = {k: int(line.split()[1]) for line in status.splitlines() for k in ("VmHWM", "VmRSS") if line.startswith(k + ":")}
    out = dict(device=device, size=size, particles=s.n, substeps=T * SUBSTEPS, **ck,
               vmhwm_mib=kb["VmHWM"] / 1024, vmrss_mib=kb["VmRSS"] / 1024, rollout_s=t1 - t0, backward_s=t2 - t1,
               grads_finite=bool(np.isfinite(g.twists).all()))
    if device != "cpu":
        out["device_used_mib"] = (free0 - wp.get_device(device).free_memory) / 2**20
    return out


def _checkpoint_sizes(cps) -> dict:
    """Checkpoints of a grad rollout: how many, MiB held in memory, MiB spilled to disk (psag/sim from
    96e39e1 keeps the first ones in memory and writes later ones to a temporary folder)."""
    try:
        mem = getattr(cps, "_mem", cps)  # a plain dict before 96e39e1
        out = dict(checkpoints=len(cps),
                   checkpoint_mib=sum(a.nbytes for c in mem.values() for a in c.values()) / 2**20)
        d = getattr(cps, "_dir", None)
        if d is not None:
            out["checkpoint_disk_mib"] = sum(e.stat().st_size for e in os.scandir(d.name)) / 2**20
        return out
    except Exception as e:  # noqa: BLE001
        return dict(checkpoints=None, checkpoint_mib=None, checkpoint_error=f"{type(e).__name__}: {e}")


def _nvidia_smi_used():
    try:
        r = subprocess.run(["nvidia-smi", "--query-gpu=memory.used", "--format=csv,noheader,nounits", "-i", "0"],
                           capture_output=True, text=True, timeout=10)
        return float(r.stdout.split()[0])
    except Exception:
        return None


def run_child(args: list[str], sample_gpu: bool = False, timeout: float = 900.0) -> dict:
    """Run this script as a child (--_child ...), return the JSON on its last stdout line."""
    peak, stop = [None], threading.Event()

    def sampler():
        while not stop.is_set():
            v = _nvidia_smi_used()
            if v is not None:
                peak[0] = v if peak[0] is None else max(peak[0], v)
            stop.wait(0.1)

    th = None
    if sample_gpu:
        base = _nvidia_smi_used()
        th = threading.Thread(target=sampler, daemon=True)
        th.start()
    try:
        p = subprocess.run([sys.executable, os.path.abspath(__file__), "--segment", str(SEGMENT), "--_child", *args], capture_output=True,
                           text=True, timeout=timeout)
    except subprocess.TimeoutExpired:
        return {"error": f"timed out after {timeout:.0f} s (--child-timeout)"}
    finally:
        stop.set()
        if th:
            th.join()
    if p.returncode != 0:
        tail = (p.stderr or p.stdout).strip().splitlines()[-12:]
        return {"error": f"exit {p.returncode}: " + " | ".join(tail)}
    out = json.loads(p.stdout.strip().splitlines()[-1])
    if sample_gpu and peak[0] is not None:
        out["nvidia_smi_peak_mib"] = peak[0]
        out["nvidia_smi_before_mib"] = base
    return out


# ------------------------------------------------------------------------------------- Taichi peer
def peer_child(size: str, arch: str, threads: int, substeps: int, repeat: int, points_file: str) -> dict:
    """A plain Taichi MLS-MPM of the same scene (forward only)."""
    import taichi as ti

    kw = dict(arch=ti.cuda if arch == "cuda" else ti.cpu, default_fp=ti.f32, log_level=ti.WARN, random_seed=0)
    if arch == "cpu" and threads:
        kw["cpu_max_num_threads"] = threads
    ti.init(**kw)
    data = np.load(points_file)  # particles and material of the engine's scene (no warp in this process)
    g = scene_geometry(SIZES[size])
    dx, bound = g["dx"], g["bound"]
    inv_dx = 1.0 / dx
    gs = tuple(int(np.ceil(BOX / dx - 1e-6)) + 1 for _ in range(3))
    x0 = data["x"].astype(np.float32)
    n = len(x0)
    p_vol = (dx / 2) ** 3
    p_mass = float(data["density"]) * p_vol
    mu, lam, ys = float(data["mu"]), float(data["lam"]), float(data["yield_stress"])
    fric = float(np.sqrt(TOOL_FRICTION * float(data["friction"])))  # the engine's contact: geometric mean
    wall_mu = 0.5
    gz = -9.81
    th = ti.Vector(TOOL_HALF)

    x = ti.Vector.field(3, ti.f32, n)
    v = ti.Vector.field(3, ti.f32, n)
    C = ti.Matrix.field(3, 3, ti.f32, n)
    F = ti.Matrix.field(3, 3, ti.f32, n)
    grid_v = ti.Vector.field(3, ti.f32, gs)
    grid_m = ti.field(ti.f32, gs)

    @ti.func
    def coulomb(vrel, nrm, mu_c):
        out = vrel
        vn = vrel.dot(nrm)
        if vn < 0.0:
            vt = vrel - vn * nrm
            out = vt * ti.max(0.0, 1.0 + mu_c * vn / (vt.norm() + 1e-12))
        return out

    @ti.kernel
    def substep(tc: ti.types.vector(3, ti.f32), tv: ti.types.vector(3, ti.f32)):
        for I in ti.grouped(grid_m):
            grid_v[I] = ti.Vector([0.0, 0.0, 0.0])
            grid_m[I] = 0.0
        for p in x:
            Xp = x[p] * inv_dx
            base = ti.max(ti.min(ti.cast(Xp - 0.5, ti.i32), ti.Vector([gs[0] - 3, gs[1] - 3, gs[2] - 3])), 0)
            fx = Xp - ti.cast(base, ti.f32)
            w = [0.5 * (1.5 - fx) ** 2, 0.75 - (fx - 1.0) ** 2, 0.5 * (fx - 0.5) ** 2]
            Fp = F[p]
            J = ti.max(Fp.determinant(), 1e-4)
            tau = mu * (Fp @ Fp.transpose() - ti.Matrix.identity(ti.f32, 3)) + lam * ti.log(J) * ti.Matrix.identity(ti.f32, 3)
            affine = (-DT * p_vol * 4.0 * inv_dx * inv_dx) * tau + p_mass * C[p]
            mv = p_mass * v[p]
            for i, j, k in ti.static(ti.ndrange(3, 3, 3)):
                off = ti.Vector([i, j, k])
                dpos = (ti.cast(off, ti.f32) - fx) * dx
                wt = w[i][0] * w[j][1] * w[k][2]
                grid_v[base + off] += wt * (mv + affine @ dpos)
                grid_m[base + off] += wt * p_mass
        for I in ti.grouped(grid_m):
            m = grid_m[I]
            if m > 1e-15:
                vg = grid_v[I] / m + DT * ti.Vector([0.0, 0.0, gz])
                q = ti.cast(I, ti.f32) * dx - tc
                d = ti.abs(q) - th
                if d.max() <= 0.0:  # inside the box tool: its nearest face's normal
                    nrm = ti.Vector([0.0, 0.0, 1.0 if q[2] > 0.0 else -1.0])
                    if d[0] >= d[1] and d[0] >= d[2]:
                        nrm = ti.Vector([1.0 if q[0] > 0.0 else -1.0, 0.0, 0.0])
                    elif d[1] >= d[2]:
                        nrm = ti.Vector([0.0, 1.0 if q[1] > 0.0 else -1.0, 0.0])
                    vg = tv + coulomb(vg - tv, nrm, fric)
                for a in ti.static(range(3)):
                    e = ti.Vector([1.0 if b == a else 0.0 for b in range(3)])
                    if I[a] < bound:
                        vg = coulomb(vg, e, wall_mu)
                    if I[a] >= gs[a] - bound:
                        vg = coulomb(vg, -e, wall_mu)
                grid_v[I] = vg
        for p in x:
            Xp = x[p] * inv_dx
            base = ti.max(ti.min(ti.cast(Xp - 0.5, ti.i32), ti.Vector([gs[0] - 3, gs[1] - 3, gs[2] - 3])), 0)
            fx = Xp - ti.cast(base, ti.f32)
            w = [0.5 * (1.5 - fx) ** 2, 0.75 - (fx - 1.0) ** 2, 0.5 * (fx - 0.5) ** 2]
            nv = ti.Vector.zero(ti.f32, 3)
            nC = ti.Matrix.zero(ti.f32, 3, 3)
            for i, j, k in ti.static(ti.ndrange(3, 3, 3)):
                off = ti.Vector([i, j, k])
                dpos = ti.cast(off, ti.f32) - fx
                wt = w[i][0] * w[j][1] * w[k][2]
                gv = grid_v[base + off]
                nv += wt * gv
                nC += (4.0 * inv_dx * wt) * gv.outer_product(dpos)
            x[p] += DT * nv
            v[p] = nv
            C[p] = nC
            Ft = (ti.Matrix.identity(ti.f32, 3) + DT * nC) @ F[p]
            U, sig, V = ti.svd(Ft)
            e = ti.Vector([ti.log(ti.max(sig[0, 0], 0.05)), ti.log(ti.max(sig[1, 1], 0.05)),
                           ti.log(ti.max(sig[2, 2], 0.05))])
            tr = e.sum()
            eh = e - tr / 3.0
            en = eh.norm()
            dg = en - ys / (2.0 * mu)
            if dg > 0.0:
                e -= (dg / en) * eh
                Ft = U @ ti.Matrix([[ti.exp(e[0]), 0.0, 0.0], [0.0, ti.exp(e[1]), 0.0], [0.0, 0.0, ti.exp(e[2])]]) @ V.transpose()
            F[p] = Ft

    def reset():
        x.from_numpy(x0)
        v.from_numpy(np.zeros_like(x0))
        C.from_numpy(np.zeros((n, 3, 3), np.float32))
        F.from_numpy(np.broadcast_to(np.eye(3, dtype=np.float32), (n, 3, 3)).copy())
        ti.sync()

    def run(T):
        tw = twist_schedule(T)[:, 0, :3]
        tc = np.array(g["tool"], np.float64)
        for k in range(T):
            tv = tw[k]
            for _ in range(SUBSTEPS):
                # the engine's collide pass sees the pose at the start of the substep
                substep(ti.Vector(tc.tolist()), ti.Vector(tv.tolist()))
                tc = tc + DT * tv
        ti.sync()

    t0 = time.perf_counter()
    reset()
    run(1)
    warm = time.perf_counter() - t0
    T = max(1, substeps // SUBSTEPS)
    N = T * SUBSTEPS
    times, cpus = [], []
    load0 = os.getloadavg()[0]
    for _ in range(repeat):
        reset()
        t0, c0 = time.perf_counter(), time.process_time()
        run(T)
        times.append(time.perf_counter() - t0)
        cpus.append(time.process_time() - c0)
    xs = x.to_numpy()
    t = min(times)
    return dict(size=size, arch=arch, threads=threads or os.cpu_count(), particles=n, grid=list(gs), substeps=N,
                warmup_s=round(warm, 2), fwd_s=round(t, 4), fwd_all_s=[round(v, 4) for v in times], fwd_rate=n * N / t,
                fwd_us_per_substep=1e6 * t / N, final_mean_x=[float(c) for c in xs.mean(0)],
                fwd_cpu_s=round(cpus[int(np.argmin(times))], 4), loadavg=[round(load0, 2), round(os.getloadavg()[0], 2)],
                finite=bool(np.isfinite(xs).all()))


# ------------------------------------------------------------------------------------------ main
def fmt_rate(r):
    return f"{r / 1e6:9.2f} M" if r else "        -"


def main() -> None:
    global SEGMENT
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--devices", default="cpu", help="engine devices, comma-separated (cpu, cuda:0)")
    ap.add_argument("--sizes", default="twin,48", help=f"comma-separated, of {list(SIZES)}")
    ap.add_argument("--gpu-sizes", default=None, help="sizes for CUDA devices (default: --sizes)")
    ap.add_argument("--substeps", type=int, default=None, help="timed substeps (default: 200 on CPU, 1000 on CUDA)")
    ap.add_argument("--repeat", type=int, default=None, help="timed repeats, best taken (default: 1 on CPU, 3 on CUDA)")
    ap.add_argument("--peer", default="cpu", help="Taichi peer archs: cpu, cuda, cpu1 (one thread); 'none' to skip")
    ap.add_argument("--memory", action="append", default=[],
                    help="DEVICE:SIZE:L1,L2,... peak memory of rollout(grad=True)+backward per length L (substeps)")
    ap.add_argument("--profile", default=None, help="SIZE: seconds per kernel, forward and backward (CPU time on the CPU, wall time on CUDA)")
    ap.add_argument("--unroll-check", default=None, metavar="DEVICE",
                    help="gradients with p2g's node loops rolled (psag/sim) against unrolled, 1 and 3 substeps")
    ap.add_argument("--profile-repeat", type=int, default=1,
                    help="runs per mode of --profile; > 1: per-kernel medians of the launches (loaded machines)")
    ap.add_argument("--profile-device", default=None, help="device of --profile (default: --devices' first, else cpu)")
    ap.add_argument("--plain-launches", action="store_true",
                    help="on CUDA, also time the engine without CUDA graphs (kernel by kernel)")
    ap.add_argument("--no-warp-adjoints", action="store_true",
                    help="skip the reference fwd+bwd with warp's generated adjoints (Simulator(adjoints='warp'))")
    ap.add_argument("--segment", type=int, default=SEGMENT,
                    help="substeps between the checkpointed backward's checkpoints (psag ground.segment)")
    ap.add_argument("--json", default=None, help="write all results here (rewritten after each part)")
    ap.add_argument("--child-timeout", type=float, default=900.0, help="seconds for each peer or memory process")
    ap.add_argument("--_child", nargs="+", help=argparse.SUPPRESS)
    a = ap.parse_args()
    SEGMENT = a.segment

    if a._child:
        kind, rest = a._child[0], a._child[1:]
        if kind == "mem":
            res = mem_child(rest[0], rest[1], int(rest[2]))
        elif kind == "unroll":
            res = unroll_child(rest[0], int(rest[1]), int(rest[2]), rest[3])
        else:
            res = peer_child(rest[0], rest[1], int(rest[2]), int(rest[3]), int(rest[4]), rest[5])
        print(json.dumps(res))
        return

    devices = [d for d in a.devices.split(",") if d and d != "none"]
    results = dict(host=platform.node(), cpu_count=os.cpu_count(), python=platform.python_version(), segment=SEGMENT,
                   numpy=np.__version__, loadavg=list(os.getloadavg()), engine=[], peer=[], memory=[], notes=[])
    wp = None
    if devices or a.memory or a.unroll_check:  # the engine is needed; a peer-only run needs no warp
        from psag.sim.init import ensure_warp

        ensure_warp()
        import warp as wp

        results["warp"] = wp.__version__
    try:
        import taichi
        results["taichi"] = ".".join(map(str, taichi.__version__))
    except Exception as e:  # noqa: BLE001
        results["taichi"] = f"not importable: {e}"
    smi = _nvidia_smi_used() is not None
    if (wp is not None and wp.get_cuda_device_count()) or smi:
        results["gpu"] = wp.get_device("cuda:0").name if wp is not None and wp.get_cuda_device_count() else "(warp absent)"
        r = subprocess.run(["nvidia-smi", "--query-gpu=name,memory.total,driver_version,clocks.max.memory",
                            "--format=csv,noheader"], capture_output=True, text=True)
        results["nvidia_smi"] = r.stdout.strip()

    def save():
        if a.json:
            os.makedirs(os.path.dirname(os.path.abspath(a.json)), exist_ok=True)
            with open(a.json, "w") as f:
                json.dump(results, f, indent=1)

    peer_archs = [p for p in a.peer.split(",") if p and p != "none"]
    print(f"# psag.sim MLS-MPM benchmark: warp {results.get('warp', '-')}, {results.get('nvidia_smi', 'no GPU')}, "
          f"{os.cpu_count()} CPUs, taichi {results['taichi']}", flush=True)
    for dev in devices:
        if dev == "cpu" and not wp.is_cpu_available():
            results["notes"].append("engine on cpu not run: this warp has no CPU device (no warp-clang.so)")
            print(results["notes"][-1], flush=True)
            continue
        cuda = dev != "cpu"
        sizes = (a.gpu_sizes or a.sizes) if cuda else a.sizes
        substeps = a.substeps or (1000 if cuda else 200)
        repeat = a.repeat or (3 if cuda else 1)
        for size in sizes.split(","):
            try:
                r = bench_engine(size, dev, substeps, repeat, warp_adjoints=not a.no_warp_adjoints,
                                 plain_launches=a.plain_launches)
            except Exception as e:  # noqa: BLE001
                r = dict(size=size, device=dev, error=f"{type(e).__name__}: {e}")
            results["engine"].append(r)
            save()
            if "error" in r:
                print(f"engine {dev:7s} {size:>4s}: ERROR {r['error']}", flush=True)
                continue
            print(f"engine {dev:7s} {size:>4s} n={r['particles']:7d} grid={r['res']}^3 N={r['substeps']}: "
                  f"fwd {fmt_rate(r['fwd_rate'])} p-substeps/s ({r['fwd_us_per_substep']:.0f} us/substep), "
                  f"fwd+bwd {fmt_rate(r['fb_rate'])} (ratio {r['fb_over_fwd']:.2f}x, grads finite {r['grads_finite']}); "
                  f"warm-up {r['warmup_s']} s", flush=True)
            if "warp_adj_fb_s" in r:
                print(f"       {'':7s} {'':>4s} CPU s: fwd {r['fwd_cpu_s']}, fwd+bwd {r['fb_cpu_s']} "
                      f"({r['fb_cpu_s'] / r['fwd_cpu_s']:.2f}x); with warp's adjoints: fwd+bwd ratio "
                      f"{r['warp_adj_fb_over_fwd']:.2f}x ({r['warp_adj_fb_cpu_s'] / r['fwd_cpu_s']:.2f}x CPU s); "
                      f"twist grads hand vs warp rel {r['hand_vs_warp_twist_grad_rel']:.2e}", flush=True)
            if "nograph_fwd_rate" in r:
                print(f"       {'':7s} {'':>4s} without CUDA graphs: fwd {fmt_rate(r['nograph_fwd_rate'])}, fwd+bwd "
                      f"{fmt_rate(r['nograph_fb_rate'])}; graphs vs not: max |dx| {r['graphs_vs_nograph_max_dx']:.2e} m, "
                      f"twist grad rel {r['graphs_vs_nograph_twist_grad_rel']:.2e}", flush=True)

    # the peer: same scene, each configuration in a fresh process
    arch_sizes = {}
    for p in peer_archs:
        cuda = p == "cuda"
        arch_sizes[p] = ((a.gpu_sizes or a.sizes) if cuda else a.sizes).split(",")
    pts_files = {}
    tmp = tempfile.mkdtemp(prefix="mpm_bench_")
    for p in peer_archs:
        cuda = p == "cuda"
        arch = "cuda" if cuda else "cpu"
        threads = 1 if p == "cpu1" else 0
        substeps = a.substeps or (1000 if cuda else 200)
        repeat = a.repeat or (3 if cuda else 1)
        for size in arch_sizes[p]:
            if size not in pts_files:
                pts_files[size] = os.path.join(tmp, f"{size}.npz")
                m = dough_material()
                np.savez(pts_files[size], x=block_points(SIZES[size]), density=m.density,
                         mu=m.mu, lam=m.lam, yield_stress=m.yield_stress, friction=m.friction)
            r = run_child(["peer", size, arch, str(threads), str(substeps), str(repeat), pts_files[size]],
                          timeout=a.child_timeout)
            r.setdefault("size", size)
            r["arch"], r["threads"] = arch, r.get("threads", threads)
            results["peer"].append(r)
            save()
            if "error" in r:
                print(f"peer   {p:7s} {size:>4s}: ERROR {r['error']}", flush=True)
                continue
            eng = [e for e in results["engine"] if e.get("size") == size and "error" not in e
                   and (e["device"] != "cpu") == cuda]
            vs = f", engine/peer {eng[0]['fwd_rate'] / r['fwd_rate']:.2f}x" if eng else ""
            print(f"peer   {arch}{'x' + str(r['threads']):6s} {size:>4s} n={r['particles']:7d} N={r['substeps']}: "
                  f"fwd {fmt_rate(r['fwd_rate'])} p-substeps/s ({r['fwd_us_per_substep']:.0f} us/substep){vs}; "
                  f"warm-up {r['warmup_s']} s", flush=True)

    if a.profile:
        r = profile_kernels(a.profile, a.profile_device or (devices[0] if devices else "cpu"), repeat=a.profile_repeat)
        results["profile"] = r
        save()
        for mode in ("fwd", "fwd+bwd", "fwd+bwd warp adjoints"):
            m = r[mode]
            top = ", ".join(f"{k} {v:.2f}" for k, v in list(m["kernels_ms_per_substep"].items())[:8])
            print(f"profile {r['device']} {r['size']} {mode}: {m['total_ms_per_substep']:.2f} ms/substep; "
                  f"{top}; outside kernels {m['other_ms_per_substep']:.2f}", flush=True)

    if a.unroll_check:
        results["unroll_check"] = []
        for n in (1, 3):
            r = unroll_check(a.unroll_check, n, a.child_timeout)
            results["unroll_check"].append(r)
            save()
            print(f"rolled vs unrolled node loops, {a.unroll_check}, {n} substep(s): "
                  f"{r.get('rel_diff', r.get('error'))}", flush=True)

    for spec in a.memory:
        parts = spec.split(":")
        dev = ":".join(parts[:-2])
        size, lengths = parts[-2], [int(v) for v in parts[-1].split(",")]
        for L in lengths:
            r = run_child(["mem", dev, size, str(L)], sample_gpu=dev != "cpu", timeout=a.child_timeout)
            r.setdefault("device", dev)
            r.setdefault("size", size)
            r.setdefault("substeps", L)
            results["memory"].append(r)
            save()
            if "error" in r:
                print(f"memory {dev:7s} {size:>4s} L={L}: ERROR {r['error']}", flush=True)
                continue
            extra = ""
            if "device_used_mib" in r:
                extra = f", device pool {r['device_used_mib']:.0f} MiB, nvidia-smi peak {r.get('nvidia_smi_peak_mib')} MiB"
            disk = f", {r['checkpoint_disk_mib']:.0f} MiB on disk" if "checkpoint_disk_mib" in r else ""
            print(f"memory {dev:7s} {size:>4s} n={r['particles']} L={r['substeps']}: VmHWM {r['vmhwm_mib']:.0f} MiB "
                  f"(checkpoints: {r['checkpoints']}, {r['checkpoint_mib'] or 0:.0f} MiB in memory{disk}){extra}; "
                  f"rollout {r['rollout_s']:.1f} s + backward {r['backward_s']:.1f} s", flush=True)
    save()


if __name__ == "__main__":
    main()
