"""Trajectory following (TF) baseline: the demonstrated tool trajectory replayed in the world frame.

The tool's poses of the ungrounded PSAG are in the demonstration's table frame (z up, table top at
z = 0), whose origin lies under the demonstration camera's centre and whose x follows that camera's
x axis (psag.graph.anchor): an accident of where the video was shot from, often half a metre from
the work. TF therefore anchors the demonstration's workspace centre, its anchor object's centre
(the receptacle the tool acts over, else the object: psag.transfer.retarget) dropped onto the table
plane, at the cell's scene origin (transfer.cell.scene_origin, where the cell's scenes are laid out),
and replays the poses from there with the world's axes kept: a translation only, and nothing of the
test scene's perception is used (the other arm of the avocado task holds its start configuration),
no force targets, position control. It succeeds only where the test objects lie, and are turned,
as the demonstration's were about its workspace centre.
"""
from __future__ import annotations

import numpy as np

from psag.execute.methods import MethodContext, MethodProgram
from psag.execute.methods.common import (as_method_error, contact_phase, library_points, method_program, planned,
                                         video_of)


def workspace_centre(demo) -> np.ndarray:
    """The demonstration's workspace centre in its table frame: its anchor object's centre (CoM) where
    first seen, on the table plane (z = 0)."""
    f = demo.anchor_frame
    T = np.asarray(f.world_from_object, float)
    c = T[:3, :3] @ np.asarray(f.com, float) + T[:3, 3]
    return np.array([c[0], c[1], 0.0])


def program(ctx: MethodContext) -> MethodProgram:
    from psag.transfer.retarget import read_demo

    with as_method_error("tf"):
        demo = read_demo(video_of(ctx), ctx.demo_graph, library_points(ctx))
        centre = workspace_centre(demo)
        cell_from_table = np.eye(4)
        cell_from_table[:3, 3] = np.asarray(ctx.transfer.cell.scene_origin, float) - centre
        X = cell_from_table @ demo.tool_world
        pp = planned(ctx, X, demo.times, None, demo.tool_label, None, "tf")
        phase = contact_phase(ctx.demo_graph, demo.tool, demo.tool_world)
    return method_program(pp, phase, "position", {"method": "tf", "psag": str(ctx.demo_graph),
                                                  "workspace_centre": centre.tolist(), "anchor": demo.anchor,
                                                  "cell_from_table": cell_from_table.tolist()})
