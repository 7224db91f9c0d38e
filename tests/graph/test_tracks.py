"""Broken tracks: a tracker's hand-over is joined back into one track; two objects of a label stay two."""
import numpy as np

from psag.graph.tracks import drop_below_support, join_broken_tracks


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


def test_a_false_detection_under_the_table_is_background_and_no_longer_keeps_two_tracks_apart():
    """The knife is track 4 in frames 0-4 and track 6 from frame 5 on; track 6 starts at frame 2 on a
    false detection of the floor seen past the table's edge (25 cm under the table plane), seen with
    track 4 for three frames. Without it the two are one knife; the table (the support, at z = 0) and a
    cup standing on it (its bottom at the plane, depth noise dipping it under) are kept whole."""
    inst = _masks()
    heights = np.full((10, 20, 30), 0.05)
    heights[:, :, 24:] = -0.25                   # the floor beyond the table's edge
    heights[:, 15:20, :24] = 0.0                 # the table top
    heights[:, 10:15, 2:6] = np.linspace(-0.012, 0.08, 5)[:, None]   # a cup's side, its bottom rows noisy
    heights[3, 0, 0] = np.nan                    # a pixel without depth
    for t in range(10):
        inst[t, 15:20, :24] = 5
        inst[t, 10:15, 2:6] = 8
        if t <= 4:
            inst[t, 2:6, 2 + t:8 + t] = 4
        if 2 <= t <= 4:
            inst[t, 2:5, 25:28] = 6              # on the floor
        if t >= 5:
            inst[t, 2:6, 2 + t:8 + t] = 6
    tracks = {4: "knife", 5: "table", 6: "knife", 8: "cup"}
    assert join_broken_tracks(inst, tracks)[1] == tracks          # seen together for 3 frames: two knives
    out, still, removed = drop_below_support(inst, tracks, lambda t: heights[t], {5})
    assert removed == [(6, 2), (6, 3), (6, 4)] and still == tracks
    np.testing.assert_array_equal(out[:, :, 24:], 0)
    np.testing.assert_array_equal(out[:, :, :24], inst[:, :, :24])
    joined, kept = join_broken_tracks(out, still)
    assert kept == {4: "knife", 5: "table", 8: "cup"}


def test_a_track_seen_only_under_the_table_is_gone_and_the_support_is_never_dropped():
    inst = _masks(4)
    inst[:, 15:20, :] = 5
    inst[:, 2:5, 2:5] = 3
    heights = np.full((4, 20, 30), -0.2)         # a table tilted in a wrong anchoring: still the support
    out, still, removed = drop_below_support(inst, {3: "cup", 5: "table"}, lambda t: heights[t], {5})
    assert still == {5: "table"} and {k for k, _ in removed} == {3}
    np.testing.assert_array_equal(out == 5, inst == 5)
