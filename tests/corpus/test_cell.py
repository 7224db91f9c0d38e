"""The robot cell's view: ring cameras look at the scene, the sensor's holes and noise, files round-trip."""
import dataclasses

import numpy as np
import pytest

from psag.corpus.cell import CellConfig, CellView, DepthNoise, render_cell, ring_cameras, write_cell
from psag.corpus.scene import load_spec

SMALL = CellConfig(cameras=2, width=320, height=240)


def test_ring_cameras_look_at_the_scene_centre():
    cfg = CellConfig()
    cams = ring_cameras(cfg)
    assert len(cams) == 8
    centre = np.asarray(cfg.scene_origin) + [0, 0, cfg.target_z_m]
    for c in cams:
        uv, z = c.project(centre[None])
        assert z[0] > 0.4
        # mounting jitter of a few degrees keeps the centre near the image centre
        assert np.all(np.abs(uv[0] - [cfg.width / 2, cfg.height / 2]) < 0.12 * cfg.width)


def test_cell_render_depth_matches_truth_within_the_noise_model(tmp_path):
    spec = load_spec("test/cutting_vegetable_tomato")
    r = render_cell(spec, SMALL, seed=0)
    clean = render_cell(spec, dataclasses.replace(SMALL, noise=DepthNoise(sigma_m=0, sigma_per_m2=0, quantum_m=1e-9,
                                                                         edge_drop=0, dropout=0)), seed=0)
    ok = (r.depth > 0) & (clean.depth > 0)
    z = clean.depth[ok]
    err = r.depth[ok] - z
    near, far = z < np.quantile(z, 0.3), z > np.quantile(z, 0.7)
    assert abs(err.mean()) < 1e-3
    assert err[far].std() > err[near].std()              # noise grows with range
    assert (r.depth == 0).mean() > (clean.depth == 0).mean()   # holes at edges and random dropout
    paths = write_cell(r, tmp_path / "cell")
    v = CellView(tmp_path / "cell")
    assert v.n_cameras == 2 and v.size == (320, 240)
    np.testing.assert_array_equal(v.depth(1), r.depth[1])
    np.testing.assert_array_equal(v.rgb(0), r.rgb[0])
    gt = v.ground_truth()
    assert "tomato" in gt.objects and "knife" not in gt.objects      # the arm holds the knife
    assert v.prompt == "table. board. tomato." and paths["prompt"].name == "prompt.txt"
    assert paths["cell_gt"].name == "cell_gt.json"


@pytest.mark.parametrize("scene, prompt", [
    ("rolling_dough_large", "table. board. dough."),       # no pin, no hand (the arm's), no cup or bottle (clutter)
    ("cutting_avocado_firm", "table. avocado."),           # the board it lies on is no part of the task's roles
    ("pouring_liquid_tall_cup", "table. cup."),            # the liquid is in the carton the arm holds
])
def test_the_cells_prompt_names_what_the_task_involves_and_the_cameras_see(scene, prompt):
    from psag.corpus.cell import cell_prompt
    assert cell_prompt(load_spec(f"test/{scene}")) == prompt
