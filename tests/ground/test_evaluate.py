"""The force comparison: the twin's force is the mean force vector over an action step, so the
truth it is compared with is the magnitude of the corpus's mean force vector over the same frames."""
from types import SimpleNamespace

import numpy as np

from psag.corpus.io import WRENCH
from psag.ground.actions import Schedule
from psag.ground.evaluate import force_metrics


def test_a_sawing_force_is_compared_as_its_mean_vector(tmp_path):
    # 8 frames at 10 fps; the knife is pushed down by 1 N and sawn along x by +-2 N frame by frame
    rows = []
    for f in range(9):
        fx = 0.0 if f == 0 else (2.0 if f % 2 else -2.0)
        fz = 0.0 if f == 0 else 1.0
        rows.append(dict(frame=f, time=f * 0.1, collider="knife", force=[fx, 0.0, fz], torque=[0.0, 0.0, 0.0],
                         work=0.0, origin=[0.0, 0.0, 0.0]))
    WRENCH.write(rows, tmp_path / "wrench.parquet")
    sched = Schedule(0.0, 0.2, 4, np.zeros(4, int))            # 2 frames per action step
    wrench = np.zeros((4, 1, 6))
    wrench[:, 0, 2] = 1.0                                        # the twin's mean force: 1 N down
    g = SimpleNamespace(schedule=sched, wrench=wrench,
                        twin=SimpleNamespace(scene=SimpleNamespace(colliders=[SimpleNamespace(name="knife")])))
    m = force_metrics(None, g, tmp_path, {"knife": "knife"})["knife"]
    np.testing.assert_allclose(m["true_force_N"], [1.0, 1.0, 1.0, 1.0])     # the mean magnitude would be 2.24
    assert m["rmse_N"] < 1e-9 and m["peak_error_pct"] < 1e-6
