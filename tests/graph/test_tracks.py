"""Broken tracks: a tracker's hand-over is joined back into one track; two objects of a label stay two."""
import numpy as np

from psag.graph.tracks import join_broken_tracks


def _masks(n_frames: int = 10) -> np.ndarray:
    return np.zeros((n_frames, 20, 30), np.uint16)


def test_a_track_lost_and_restarted_is_joined_into_the_first():
    """The hand is track 1 in frames 0-4 and track 6 from frame 4 on; at frame 4 its mask is split
    between the two (adjacent halves), and it is missing in frame 7. A board (track 2) is seen throughout."""
    inst = _masks()
    for t in range(10):
        inst[t, 15:20, :] = 2
        if t < 4:
            inst[t, 2:8, 2 + t:8 + t] = 1
        elif t == 4:
            inst[t, 2:8, 6:9] = 1
            inst[t, 2:8, 9:12] = 6
        elif t != 7:
            inst[t, 2:8, 2 + t:8 + t] = 6
    out, tracks = join_broken_tracks(inst, {1: "hand", 2: "board", 6: "hand"})
    assert tracks == {1: "hand", 2: "board"}
    np.testing.assert_array_equal(out == 1, (inst == 1) | (inst == 6))
    np.testing.assert_array_equal(out == 2, inst == 2)
    assert not (out == 6).any()


def test_objects_of_one_label_seen_together_stay_apart():
    """A cut's piece (track 7) is seen beside its pizza (track 3) for five frames, a second cup
    (track 5) with the first (track 4) in two: neither pair is joined."""
    inst = _masks()
    for t in range(10):
        inst[t, 2:8, 2:10] = 3
        if t >= 5:
            inst[t, 2:8, 10:14] = 7             # adjacent to the pizza
        if t <= 5:
            inst[t, 12:18, 2:6] = 4
        if t >= 4:
            inst[t, 12:18, 20:24] = 5           # seen with cup 4 in frames 4 and 5
    tracks = {3: "pizza", 4: "cup", 5: "cup", 7: "pizza"}
    out, kept = join_broken_tracks(inst, tracks)
    assert kept == tracks
    assert out is inst


def test_tracks_of_other_labels_are_never_joined():
    inst = _masks(6)
    inst[:3, 2:8, 2:8] = 1
    inst[3:, 2:8, 2:8] = 2
    out, kept = join_broken_tracks(inst, {1: "knife", 2: "slicer"})
    assert kept == {1: "knife", 2: "slicer"} and out is inst
