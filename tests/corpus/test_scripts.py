"""Scripted plans: a holding hand's pull follows the tool's motion, and a bad pull is named."""
import pathlib

import numpy as np
import pytest

from psag.corpus import CorpusError
from psag.corpus.config import CorpusConfig, SimulationConfig
from psag.corpus.scene import load_spec
from psag.corpus.scripts import plan
from psag.corpus.world import build_world

SECONDS = 3.0


def test_the_avocado_hand_pulls_its_half_only_after_the_knife_is_out():
    spec = load_spec("cutting_avocado")
    p = plan(spec, SECONDS, "cutting_avocado")
    pull = spec.script["pull"]
    hand, offset, share = pull["hand"], np.asarray(pull["offset"], float), float(pull["share"])
    assert p.movers == ["knife", hand]
    t_pull = SECONDS - share * (SECONDS - p.approach_end)
    assert ("pull", pytest.approx(t_pull), SECONDS) in [(a, pytest.approx(b), c) for a, b, c in p.phases]
    # the knife's own motion ends where the pull starts, back at its start pose (lifted out)
    assert p.times[-1] == pytest.approx(t_pull)
    knife0 = spec.object("knife").pose
    np.testing.assert_allclose(p.pose_at(t_pull), knife0, atol=1e-12)
    np.testing.assert_allclose(p.pose_at(SECONDS), knife0, atol=1e-12)
    H = spec.object(hand).pose
    for t in (0.0, p.approach_end, 0.5 * (p.approach_end + t_pull), t_pull):
        np.testing.assert_allclose(p.pose_at(t, hand), H, atol=1e-12)
    # smoothstep from H to H + offset over the first 80% of the pull, then held; s(1/2) = 1/2
    t_done = t_pull + 0.8 * (SECONDS - t_pull)
    for t, s in ((0.5 * (t_pull + t_done), 0.5), (t_done, 1.0), (SECONDS, 1.0)):
        T = p.pose_at(t, hand)
        np.testing.assert_allclose(T[:3, 3], H[:3, 3] + s * offset, atol=1e-12)
        np.testing.assert_allclose(T[:3, :3], H[:3, :3], atol=1e-12)


def test_a_moving_holding_hand_grips_and_a_still_one_pushes_out():
    cfg = CorpusConfig(sim=SimulationConfig(res=24, particles=800, dt=1e-3))
    world = build_world(load_spec("cutting_avocado"), cfg, 0, "cutting_avocado")
    cols = {c.name: c for c in world.sim_scene.colliders}
    assert cols["left_hand"].kinematic and not cols["left_hand"].push_out
    assert cols["knife"].kinematic and cols["knife"].push_out
    still = build_world(load_spec("test/cutting_avocado_firm"), cfg, 0, "firm")
    hands = [c for c in still.sim_scene.colliders if c.name in {h.name for h in still.hands}]
    assert hands and all(c.push_out and not c.kinematic for c in hands)


def _spec_with_pull(tmp_path: pathlib.Path, pull: str, hand_physics: str = "tool") -> str:
    text = (pathlib.Path(load_spec("cutting_avocado").source).read_text()
            .replace("physics: tool, pos: [-0.01", f"physics: {hand_physics}, pos: [-0.01"))
    start = text.index("pull: {")
    end = text.index("}", start) + 1
    p = tmp_path / "avocado.yaml"
    p.write_text(text[:start] + pull + text[end:])
    return str(p)


@pytest.mark.parametrize("pull, physics, words", [
    ("pull: {hand: knife, offset: [0, 0.05, 0]}", "tool", ["hand 'knife'", "holding hand"]),
    ("pull: {hand: right_hand, offset: [0, 0.05, 0]}", "tool", ["hand 'right_hand'"]),
    ("pull: {hand: left_hand, offset: [0, 0.05, 0]}", "static", ["hand 'left_hand'", "physics tool"]),
    ("pull: {hand: left_hand}", "tool", ["script.pull must be"]),
    ("pull: {hand: left_hand, offset: [0, 0.05]}", "tool", ["offset", "3-vector"]),
    ("pull: {hand: left_hand, offset: [0, 0.05, 0], share: 1.0}", "tool", ["share 1.0"]),
])
def test_a_bad_pull_fails_naming_the_video_and_the_key(tmp_path, pull, physics, words):
    spec = load_spec(_spec_with_pull(tmp_path, pull, physics))
    with pytest.raises(CorpusError) as err:
        plan(spec, SECONDS, "my_video")
    msg = str(err.value)
    assert "my_video" in msg and "script.pull" in msg
    for w in words:
        assert w in msg

