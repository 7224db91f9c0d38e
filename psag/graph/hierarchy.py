"""Objects of interest: interaction levels propagated from the hands, and roles inferred from contacts.

Levels: the hands are 0 (the only given roots); an object in contact with a level-k object at some
frame is level k+1, where the level-k object passes interaction on only if it is a hand or is
dynamic: it moves or deforms (its points move by more than the motion threshold, measured by
`cloud_motion`, which is blind to what occlusion hides or reveals) or it splits. A still object
is kept when reached but stops the propagation, so the table the hand brushes against does not
pull in every distractor standing on it, while the water poured into the cup and the dough
spreading on the board do reach their receptacle. Objects beyond `levels` or never reached are
distractors and are dropped.
Perceived clouds jitter from frame to frame (depth noise, residual scale drift): a still object's
points "move" by centimetres. `is_dynamic` therefore judges motion against the object's own noise
floor (`frame_jitter`: how much its centroid jitters about a smooth track) times a factor: a jittering
mug stays still, a knife carried across the board does not. A tool sawing or rolling back and forth
within a few frames per stroke jitters by its own motion, which would then hide that motion; so the
floor is at most the video's (`scene_jitter`: the median object's, most objects standing still).
And only contacts that persist for a
few frames (`persistent_frames`: consecutive but for gaps of `contact_gap_frames`, where a
distance flickers about the threshold) carry interaction: a noisy cloud brushing its neighbour for
one frame does not pull it in.
Roles (pieces count as their body): the tool is what the hand holds and moves, the level-1 object
the hands touch that moves most; the object is what the tool acts on: of the tool's partners one
it cuts (that splits), else material it moves or deforms (a dynamic one of a deformable category:
the poured water, not the cup whose rim the carton's lip passes over), else a dynamic one, else
any, the longest touched (the water, not the table the carton stood on; the pizza, not the board
under the cut); the receptacle is what holds or
receives the object, the kept object it touches longest besides the tool (the board under the cut,
the cup poured into; a hand holding the avocado); the support (the table) is `support`. Objects
kept without a role are `other` if they move, else distractors the hand brushed, dropped.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.spatial import cKDTree


@dataclass
class Hierarchy:
    levels: dict[str, int]                # kept objects -> level (0 = hand)
    roles: dict[str, str]                 # kept objects -> hand | tool | object | receptacle | other
    dropped: list[str]                    # objects seen but never reached within the levels
    receptacle: str | None
    dynamic: set[str]                     # objects that pass interaction on (besides the hands)


def cloud_motion(frames: list[np.ndarray], quantile: float = 0.75) -> float:
    """How far a sequence of point clouds moves: max over frames of a robust distance to the first.

    Per frame, the `quantile` of nearest-neighbour distances from the frame's points to the first
    cloud and from the first cloud to the frame's, the smaller of the two: what occlusion hides
    leaves one direction at zero (a subset), what it reveals the other (a superset), while a moved
    or deformed cloud is far in both. Sliding along its own flat faces shows only at its edges,
    hence a high quantile rather than the median.
    """
    frames = [f for f in frames if f is not None and len(f)]
    if len(frames) < 2:
        return 0.0
    first = cKDTree(frames[0])
    out = 0.0
    for p in frames[1:]:
        fwd = np.quantile(first.query(p)[0], quantile)
        back = np.quantile(cKDTree(p).query(frames[0])[0], quantile)
        out = max(out, float(min(fwd, back)))
    return out


def frame_jitter(frames: list[np.ndarray]) -> float:
    """The noise floor of a cloud's motion: the median second difference of its centroid track over
    sqrt(6) (the std of white noise on each frame's centroid). Steady or smoothly changing motion has
    none, so a moving object keeps its motion; a still one's jitter comes out whole."""
    frames = [f for f in frames if f is not None and len(f)]
    if len(frames) < 3:
        return 0.0
    c = np.array([f.mean(0) for f in frames])
    return float(np.median(np.linalg.norm(c[2:] - 2 * c[1:-1] + c[:-2], axis=1)) / np.sqrt(6))


def scene_jitter(tracks: list[list[np.ndarray]]) -> float | None:
    """The video's noise floor: the median frame_jitter of the objects seen in at least 3 frames (most
    stand still, so it is the perception's jitter, not a moving tool's); None if there is none."""
    js = [frame_jitter(f) for f in tracks if len([c for c in f if c is not None and len(c)]) >= 3]
    return float(np.median(js)) if js else None


def is_dynamic(frames: list[np.ndarray], threshold: float, noise_factor: float, floor: float | None = None,
               moved: float | None = None) -> bool:
    """Moves or deforms: its motion (`moved`, cloud_motion of the frames if not given) exceeds both
    `threshold` and `noise_factor` times its frame jitter, the jitter taken as at most `floor` (the
    scene's, scene_jitter) when given."""
    m = cloud_motion(frames) if moved is None else moved
    jitter = frame_jitter(frames) if floor is None else min(frame_jitter(frames), floor)
    return m > threshold and m > noise_factor * jitter


def persistent_frames(frames: set[int], min_run: int, max_gap: int = 0) -> set[int]:
    """The frames of `frames` that belong to a run of at least `min_run` of them, where a run may skip
    up to `max_gap` frames at a time (0: strictly consecutive frames). A distance that flickers about
    the contact threshold (touching, 2 mm over, touching) is one lasting contact with gaps of one frame;
    a contact seen in one frame, or in two, is still a brush."""
    out, run = set(), []
    for t in sorted(frames) + [None]:
        if run and (t is None or t - run[-1] > max_gap + 1):
            if len(run) >= min_run:
                out.update(run)
            run = []
        if t is not None:
            run.append(t)
    return out


def motion(clouds: list[dict[str, np.ndarray]], name: str, quantile: float = 0.75) -> float:
    """cloud_motion of one object's points over the frames that see it."""
    return cloud_motion([c[name] for c in clouds if name in c], quantile)


def propagate(roots: list[str], pairs: set[frozenset], max_level: int, expand: set[str] | None = None) -> dict[str, int]:
    """Hops from the roots over contact pairs, up to max_level, passing on only from `expand` (all if None)."""
    level = {r: 0 for r in roots}
    frontier = list(roots)
    while frontier:
        nxt = []
        for n in frontier:
            if level[n] >= max_level or (expand is not None and n not in expand and n not in roots):
                continue
            for p in sorted(pairs, key=sorted):  # a fixed order, not the hash seed's
                if n in p:
                    (m,) = p - {n} if len(p) == 2 else (n,)
                    if m not in level:
                        level[m] = level[n] + 1
                        nxt.append(m)
        frontier = nxt
    return level


def _longest(candidates, partner: str, contact_frames, exclude=()) -> str | None:
    best, best_n = None, 0
    for c in sorted(candidates):
        if c in exclude or c == partner:
            continue
        n = len(contact_frames.get(frozenset((c, partner)), ()))
        if n > best_n:
            best, best_n = c, n
    return best


def _carried(candidates, hands, contact_frames, moved: dict[str, float]) -> str | None:
    """The tool: of the bodies the hands touch, the one that moves most (held and moved), ties by contact."""
    score = {n: (moved.get(n, 0.0), sum(len(contact_frames.get(frozenset((h, n)), ())) for h in hands))
             for n in sorted(candidates)}
    score = {n: s for n, s in score.items() if s[1] > 0}
    return max(score, key=lambda n: score[n]) if score else None


def build_hierarchy(objects: list[str], hands: list[str], contact_frames: dict[frozenset, set[int]],
                    dynamic: set[str], max_level: int, body_of: dict[str, str] | None = None,
                    moved: dict[str, float] | None = None, support: str | None = None,
                    material: set[str] | frozenset = frozenset()) -> Hierarchy:
    """Levels and roles of `objects` (hands among them) from per-frame contacts.

    `dynamic`: objects that move, deform or split; `body_of`: piece -> the body it was cut from;
    `moved`: how far each body moves (cloud_motion; the tool is the touched body that moves most,
    by contact duration if not given); `material`: objects of a deformable category (the object is
    of them where the tool moves one); `support`: the object everything stands on (the table), role
    `support` when kept without another role. A kept object with no role that neither moves nor is
    the support is a distractor the hand brushed (the board beside the avocado held in the air):
    it is dropped.
    """
    pairs = {p for p in contact_frames if len(p) == 2}
    level = propagate([h for h in hands if h in objects], pairs, max_level, set(dynamic) | set(hands))
    kept = set(level)
    roles = {n: "hand" for n in hands if n in kept}
    body = lambda n: (body_of or {}).get(n, n)
    inter = {}
    for p, f in contact_frames.items():        # durations per body: a cut object's pieces add up
        if len(p) != 2:
            continue
        a, b = sorted(p)
        q = frozenset((body(a), body(b)))
        if len(q) < 2:
            continue
        if p <= kept:
            inter.setdefault(q, set()).update(f)
    kept_bodies = {body(n) for n in kept}
    touched = {n for n in kept_bodies - set(hands) if level.get(n) == 1}
    if moved is None:
        moved = {}
    tool = _carried(touched, hands, inter, moved)
    # the object is what the tool acts on: one it cuts first, else one that moves or deforms, else
    # the longest touched (the water, not the table the carton stood on; the pizza, not the board)
    obj = None
    if tool:
        split = {body(c) for c in (body_of or {})}
        others = kept_bodies - set(hands)
        moving = others & {body(d) for d in dynamic}
        obj = _longest(others & split, tool, inter) or _longest(moving & {body(m) for m in material}, tool, inter) or \
            _longest(moving, tool, inter) or _longest(others, tool, inter)
    receptacle = _longest(kept_bodies, obj, inter, exclude={tool}) if obj else None
    for name, role in ((tool, "tool"), (obj, "object"), (receptacle, "receptacle")):
        if name is not None and name in kept:
            roles[name] = role
    if support in kept and support not in roles:
        roles[support] = "support"
    for n in sorted(kept):
        if n not in roles and body(n) in roles:         # pieces play their body's role
            roles[n] = roles[body(n)]
        if n not in roles and n not in dynamic:
            del level[n]
        else:
            roles.setdefault(n, "other")
    dropped = sorted(set(objects) - set(level))
    return Hierarchy(level, roles, dropped, receptacle, set(dynamic))
