"""Test helpers of the execute stage: a tiny method of our own (a straight downward cut through the
perceived-or-given object), registered through psag.execute.methods.METHODS, and the contract's
dataclasses where the methods package has not landed yet."""
from __future__ import annotations

import sys
import types
from dataclasses import dataclass

import numpy as np


def methods_registry():
    """psag.execute.methods (the real one when there; else the contract's names, for these tests only)."""
    try:
        import psag.execute.methods as m
        return m
    except ImportError:
        pass
    m = types.ModuleType("psag.execute.methods")

    class MethodError(ValueError):
        pass

    @dataclass(frozen=True)
    class MethodProgram:
        program: object
        control: str
        contact_normal: object
        contact_expected: object
        notes: dict

    m.METHODS, m.MethodError, m.MethodProgram = {}, MethodError, MethodProgram
    sys.modules["psag.execute.methods"] = m
    import psag.execute
    psag.execute.methods = m
    return m


def straight_cut(transfer, task: str, center, top_z: float, bottom_z: float, seconds: float = 0.6,
                 normal=(0.0, 0.0, 1.0), force_z: float = 0.0, hold_s: float = 0.1):
    """A knife program going straight down over `center` (cell frame) from top_z to bottom_z
    (the knife's edge), through psag.transfer.run.build_program; the contact normal vertical."""
    from psag.transfer.run import build_program

    n = 7
    times = np.r_[np.linspace(0.0, seconds, n - 1), seconds + hold_s]
    z = np.r_[np.linspace(top_z, bottom_z, n - 1), bottom_z]
    X = np.tile(np.eye(4), (n, 1, 1))
    X[:, :3, 3] = np.c_[np.full(n, center[0]), np.full(n, center[1]), z]
    force = np.zeros((n, 3))
    force[:, 2] = -force_z             # the tool pushes down on the material
    program, facts = build_program(transfer, task, X, times, force, force_z != 0, "knife")
    S = len(program.arms[facts["arm"]].t)
    return program, np.tile(np.asarray(normal, float), (S, 1)), np.ones(S, bool)
