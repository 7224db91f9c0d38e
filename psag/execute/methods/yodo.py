"""YODO baseline (You Only Demonstrate Once, Wen et al. 2022): the demonstrated object-relative
trajectory replayed on the test objects.

The tool's poses of the ungrounded PSAG (the graph stage's, what the video shows) relative to its
anchor (the receptacle: the board, the cup; the object where the receptacle is a hand) are carried
onto the trial's fitted anchor by NUNOCS (category-level normalised coordinates, Wen et al. 2022 /
psag.transfer.nunocs), exactly as the transfer retargets them, and replayed: no simulation, no
grounding, no force targets, position control. contact_expected: the graph PSAG's contact phase.
"""
from __future__ import annotations

from psag.execute.methods import MethodContext, MethodProgram
from psag.execute.methods.common import as_method_error, contact_phase, method_program, planned, retargeted


def program(ctx: MethodContext) -> MethodProgram:
    with as_method_error("yodo"):
        rt = retargeted(ctx, ctx.demo_graph)
        pp = planned(ctx, rt.X_tool, rt.demo.times, None, rt.demo.tool_label, rt.frame.world_from_object[:3, 3], "yodo")
        phase = contact_phase(ctx.demo_graph, rt.demo.tool, rt.demo.tool_world)
    return method_program(pp, phase, "position", {"method": "yodo", "psag": str(ctx.demo_graph), "anchor": rt.anchor.id,
                                                  "anchor_matched_by": rt.matched})
