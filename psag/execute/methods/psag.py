"""PSAG (ours) and its ablations: the transfer stage's program with force targets, hybrid control.

As psag.transfer.run does for a test scene (paper Sec. III-C): the demonstration's PSAG (the
grounded one where there is one) is read, its anchor picked among the trial's fitted objects, the
tool's poses NUNOCS-retargeted onto it and the PSAG carried into the cell; where the method's
params say so (`reoptimise`, default the transfer's), Eq. 1 is optimised again in the cell at the
test objects' size (psag.transfer.reoptimise, the method's lambda1..3 over transfer.ground's) from
the mapped trajectory, and the program follows the grounded tool poses with the twin's forces as
force targets (where Eq. 1 cannot run, PSAG follows the mapped trajectory, as the transfer does; an
ablation of Eq. 1 then has no program). Control is hybrid (Eq. 2): per step of the tool arm, the contact normal of the
transferred PSAG's contact edges between the tool and the material (pointing from the material to
the tool); a contact frame whose edges carry no normal takes the tool's direction of motion into the
object; a frame out of contact the nearest contact frame's normal (notes say how many of each).
contact_expected: the PSAG's contact phase (the tool touching the material). The PSAG's contact with the
receptacle is kept in the cell where the baselines only replay poses: a cut's tool ends on the test board's
top between its first and last contact with the receptacle (psag.transfer.touch).

Ablations (Table I's lower rows): `psag_no_contact` re-optimises with lambda1 = 0 (no contact
term); `psag_no_ref` with lambda2 = 0 and from the IRL baseline's plunge instead of the mapped
trajectory (psag.execute.methods.irl); `psag_no_force` is PSAG under position control (k2 = 0, no
force targets).
"""
from __future__ import annotations

import pathlib

from psag.execute.methods import MethodContext, MethodError, MethodProgram
from psag.execute.methods.common import (as_method_error, contact_phase, ground_config, library_points, method_program,
                                         planned, retargeted, transferred_psag)


def _psag(ctx: MethodContext, name: str, reoptimise: bool, fixed: dict, from_demo: bool = True,
          forces: bool = True) -> MethodProgram:
    from psag.execute.methods.irl import optimised_from_plunge
    from psag.transfer.run import reoptimise_in_cell
    from psag.transfer.touch import support_contact

    if not ctx.demo_psag.is_dir():
        raise MethodError(f"{name}: no grounded PSAG at {ctx.demo_psag} (the ground stage did not ground this video)")
    with as_method_error(name):
        rt = retargeted(ctx, ctx.demo_psag)
        folder = transferred_psag(ctx, rt, ctx.demo_psag)
        # the PSAG's forces (demonstration world) turned with the anchor into the cell, as its normals are
        R = rt.frame.world_from_object[:3, :3] @ rt.demo.anchor_frame.world_from_object[:3, :3].T
        X, force = rt.X_tool, (rt.demo.force @ R.T if rt.demo.has_force else None)
        notes = {"method": name, "psag": str(ctx.demo_psag), "anchor": rt.anchor.id, "anchor_matched_by": rt.matched,
                 "reoptimised": False, "k2": ctx.params.get("k2") if forces else 0.0}
        if reoptimise and not from_demo:
            r, more = optimised_from_plunge(ctx, rt, folder, name, **fixed)
            notes.update(more)
        elif reoptimise:
            r = reoptimise_in_cell(ground_config(ctx, **fixed), folder, ctx.shapes, ctx.scene,
                                   pathlib.Path(ctx.work_dir) / "psag_grounded", library_points(ctx), rt.demo)
            notes.update(reoptimisation=r.info, reoptimise_s=r.seconds)
            if fixed and not r.ran:      # an ablation of Eq. 1 that did not run would be PSAG itself
                raise MethodError(f"{name}: Eq. 1 did not run on the test scene: {r.info['error']}")
        if reoptimise:
            notes["reoptimised"] = r.ran
            notes["lambdas"] = {k: getattr(ground_config(ctx, **fixed), k) for k in ("lambda1", "lambda2", "lambda3")}
            if r.X_tool is not None:
                X, force = r.X_tool, (r.force if r.has_force else None)
        notes["force_targets"] = "none (position control)" if not forces else (
            "grounded PSAG edges" if force is not None else "none: the PSAG carries no forces (targets zero)")
        pp = planned(ctx, X, rt.demo.times, force if forces else None, rt.demo.tool_label,
                     rt.frame.world_from_object[:3, 3], name, support_contact(rt))
        phase = contact_phase(folder, rt.demo.tool, X)
    return method_program(pp, phase, "hybrid" if forces else "position", notes)


def _reoptimise(ctx: MethodContext) -> bool:
    return bool(ctx.params.get("reoptimise", ctx.transfer.reoptimise))


def program(ctx: MethodContext) -> MethodProgram:
    return _psag(ctx, "psag", _reoptimise(ctx), {})


def no_contact(ctx: MethodContext) -> MethodProgram:
    return _psag(ctx, "psag_no_contact", True, {"lambda1": 0.0})


def no_ref(ctx: MethodContext) -> MethodProgram:
    return _psag(ctx, "psag_no_ref", True, {"lambda2": 0.0}, from_demo=False)


def no_force(ctx: MethodContext) -> MethodProgram:
    return _psag(ctx, "psag_no_force", _reoptimise(ctx), {}, forces=False)

