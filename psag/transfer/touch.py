"""A cut goes down to the board: the PSAG's contact between the tool and its receptacle, kept in the cell.

Where the tool divides the object it acts on (the PSAG has pieces of it) and a contact edge joins the
tool and the receptacle the object rests on (the knife on the board at the bottom of the cut), the
robot's tool touches the test receptacle's top at those frames: its lowest point (its own shapes, not the
demonstration's fitted tool) is put on the top of the test receptacle's fitted shape (its box in the
canonical frame the path is mapped by; on the default profile's four test boards 0-0.8 mm from the true
top, where the upper face's most populated height in the raw cluster was 0.8-1.4 mm off). The
mapped path's height there is otherwise only as good as the video's tool pose fit and the two boards'
thickness estimates, and a blade a few millimetres high leaves the cut joined at the bottom (a blade a
centimetre low drives the arm into the board). From the first to the last contact frame the tool stays
on the board (between them too: the default pizza PSAG's slicer rises 4 cm over the pizza, where the
pizza hides the wheel, between touching the board on either side); the correction eases in over the
approach and out over the retreat (psag.transfer.nunocs.contact_weight), so the path starts and ends where
the map has it. Only the vertical changes.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from psag.transfer.nunocs import contact_weight

@dataclass(frozen=True)
class SupportContact:
    contact: np.ndarray       # (T,) bool per tool frame: the PSAG's tool touches its receptacle
    top_z: float              # the test receptacle's top face, cell z [m]
    receptacle: str           # the test receptacle's id


def support_contact(rt) -> SupportContact | None:
    """The tool-receptacle contact to keep (module docstring) of a demonstration retargeted onto a test
    scene (psag.transfer.run.Retargeted): the test receptacle's top face is the top of its fitted shape's
    box in the canonical frame the path is mapped by (level). None where the PSAG has none to keep: the
    tool divides nothing, its anchor is not a receptacle, it never touches it, or the test anchor stands
    in for it by size, not as one of its category (a board perceived as a pizza: its top is no support)."""
    demo = rt.demo
    c = getattr(demo, "anchor_contact", None)
    if not demo.divides or demo.anchor_role != "receptacle" or c is None or not np.any(c) \
            or not rt.matched.startswith("category"):
        return None
    top = float(rt.frame.from_nunocs(np.array([[0.0, 0.0, 0.5]]))[0, 2])
    return SupportContact(np.asarray(c, bool), top, rt.anchor.id)


def lowered_onto(X_key: np.ndarray, t_key: np.ndarray, shapes, contact: np.ndarray,
                 top_z: float) -> tuple[np.ndarray, np.ndarray]:
    """(key poses, vertical correction per key [m]) of the robot tool's key poses X_key (cell) at times
    t_key with its lowest point (shapes, psag.robot.geometry) on top_z from the first to the last key in
    `contact` (those between too: a cut that touches the board on both sides of the object crossed it at
    the board, and the video's tool pose rises where the object hides the blade), the first and last keys'
    corrections eased in before and out after them (contact_weight)."""
    from psag.robot.geometry import lowest_z

    X = np.array(X_key, float)
    t, c = np.asarray(t_key, float), np.asarray(contact, bool)
    idx = np.flatnonzero(c)
    if len(idx) == 0:
        return X, np.zeros(len(X))
    k0, k1 = int(idx[0]), int(idx[-1])
    gap = np.array([top_z - lowest_z(shapes, x) for x in X])
    d = np.concatenate([np.full(k0, gap[k0]), gap[k0:k1 + 1], np.full(len(X) - k1 - 1, gap[k1])])
    dz = contact_weight(t, c) * d
    X[:, 2, 3] += dz
    return X, dz
