"""IRL never uses the demonstrated trajectory: Eq. 1 from a plunge, with the contact terms only."""
import numpy as np
import pytest

from psag.execute.methods import METHODS
from tests.execute.methods import cases as C

HOME = C.pose([0.5, 0.0, 0.01])


@pytest.mark.slow
def test_irl_ignores_the_demo_tool_path(tmp_path):
    from psag.execute.methods.irl import CLEARANCE_M, start_orientation

    lib = C.library(tmp_path / "shapes")
    cfg = C.transfer_config()
    model = C.scene_model(lib, HOME)
    R = start_orientation(C.context(tmp_path, "probe", model, tmp_path, lib, tmp_path / "shapes", cfg))
    demo_a = C.write_psag(tmp_path / "demo_a", C.knife_path(R))
    demo_b = C.write_psag(tmp_path / "demo_b", C.knife_path(R, offset=(0.02, -0.01, 0.01), drop=0.04))
    a = METHODS["irl"](C.context(tmp_path, "irl_a", model, demo_a, lib, tmp_path / "shapes", cfg))
    b = METHODS["irl"](C.context(tmp_path, "irl_b", model, demo_b, lib, tmp_path / "shapes", cfg))
    np.testing.assert_array_equal(C.tool_arm(a).tool_pose, C.tool_arm(b).tool_pose)
    assert a.control == "position" and a.contact_normal is None and a.notes["lambda2"] == 0.0
    assert a.notes["reoptimisation"]["program_from"] == "grounded trajectory"
    # it starts where the plunge starts: above the cucumber's top by the clearance, over its centre
    cuc = model.objects[1].points
    from tests.execute.methods.test_methods import mounted
    X0 = C.tool_arm(a).tool_pose[0] @ np.linalg.inv(mounted(cfg))
    np.testing.assert_allclose(X0[:3, 3], [*(cuc.min(0)[:2] + cuc.max(0)[:2]) / 2, cuc.max(0)[2] + CLEARANCE_M],
                               atol=1e-6)
    # and the demonstrated path is not what it follows (YODO replays that one)
    y = METHODS["yodo"](C.context(tmp_path, "yodo", model, demo_a, lib, tmp_path / "shapes", cfg))
    assert np.linalg.norm(C.tool_arm(y).tool_pose[0, :3, 3] - C.tool_arm(a).tool_pose[0, :3, 3]) > 0.01
