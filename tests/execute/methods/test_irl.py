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
    # the same relations (contact regions on the cucumber), another knife path
    demo_b = C.write_psag(tmp_path / "demo_b", C.knife_path(R, offset=(0.02, -0.01, 0.01), drop=0.04),
                          X_contact=C.knife_path(R))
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


@pytest.mark.slow
def test_ablations_of_eq1_run_it_with_their_lambda_off(tmp_path):
    from psag.execute.methods.irl import CLEARANCE_M, start_orientation
    from tests.execute.methods.test_methods import mounted

    lib = C.library(tmp_path / "shapes")
    cfg = C.transfer_config()
    model = C.scene_model(lib, HOME)
    R = start_orientation(C.context(tmp_path, "probe", model, tmp_path, lib, tmp_path / "shapes", cfg))
    demo = C.write_psag(tmp_path / "demo", C.knife_path(R))
    nc = METHODS["psag_no_contact"](C.context(tmp_path, "nc", model, demo, lib, tmp_path / "shapes", cfg))
    assert nc.notes["reoptimised"] and nc.notes["lambdas"]["lambda1"] == 0.0 and nc.control == "hybrid"
    assert all(s["before"]["C"] >= 0 for s in nc.notes["reoptimisation"]["subtasks"])
    # from the mapped trajectory: it starts where the demo's knife starts, carried onto the board
    X0 = C.tool_arm(nc).tool_pose[0] @ np.linalg.inv(mounted(cfg))
    from psag.execute.methods.iw import com_frame
    from psag.transfer.retarget import read_demo
    c0 = com_frame(read_demo("v", demo, lib).anchor_frame)[:3, 3]       # the demo board's centre
    np.testing.assert_allclose(X0[:3, 3], C.knife_path(R)[0, :3, 3] - c0 + HOME[:3, 3], atol=1e-6)
    nr = METHODS["psag_no_ref"](C.context(tmp_path, "nr", model, demo, lib, tmp_path / "shapes", cfg,
                                          {"lambda2": 5.0}))
    assert nr.notes["lambdas"]["lambda2"] == 0.0          # the ablation's zero is not the params' to undo
    cuc = model.objects[1].points
    X0 = C.tool_arm(nr).tool_pose[0] @ np.linalg.inv(mounted(cfg))
    np.testing.assert_allclose(X0[:3, 3], [*(cuc.min(0)[:2] + cuc.max(0)[:2]) / 2, cuc.max(0)[2] + CLEARANCE_M],
                               atol=1e-6)
