"""Trajectory following (TF) baseline: the demonstrated tool trajectory replayed in the world frame.

The tool's poses of the ungrounded PSAG, in the demonstration's table frame (z up, table top at
z = 0), are placed in the cell with that frame at the cell's scene origin (transfer.cell.scene_origin,
where the cell's scenes are laid out) and replayed as they are: the test objects' poses are not used
(the other arm of the avocado task holds its start configuration), no force targets, position control.
It succeeds only where the test objects lie where the demonstration's did. The perceived PSAG's table
frame has its origin under the demonstration camera's centre and x along that camera's x axis
(psag.graph.anchor), so the replay sits where the video's camera happened to look from.
"""
from __future__ import annotations

import numpy as np

from psag.execute.methods import MethodContext, MethodProgram
from psag.execute.methods.common import (as_method_error, contact_phase, library_points, method_program, planned,
                                         video_of)


def program(ctx: MethodContext) -> MethodProgram:
    from psag.transfer.retarget import read_demo

    with as_method_error("tf"):
        demo = read_demo(video_of(ctx), ctx.demo_graph, library_points(ctx))
        cell_from_table = np.eye(4)
        cell_from_table[:3, 3] = ctx.transfer.cell.scene_origin
        X = cell_from_table @ demo.tool_world
        pp = planned(ctx, X, demo.times, None, demo.tool_label, None, "tf")
        phase = contact_phase(ctx.demo_graph, demo.tool, demo.tool_world)
    return method_program(pp, phase, "position", {"method": "tf", "psag": str(ctx.demo_graph),
                                                  "cell_from_table": cell_from_table.tolist()})
