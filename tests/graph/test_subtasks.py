"""Subtask boundaries where contacts change, debounced, with the next subtask's relations as goal."""
from psag.graph.subtasks import boundary_error, debounce, split_subtasks

A, B = frozenset(("hand", "knife")), frozenset(("knife", "cucumber"))


def test_boundaries_and_goals_follow_contact_changes():
    sets = [frozenset()] * 3 + [frozenset({A})] * 3 + [frozenset({A, B})] * 4 + [frozenset({A})] * 2
    subs = split_subtasks(sets, {}, min_frames=2)
    assert [(s.start, s.end, s.trigger) for s in subs] == [(0, 3, "start"), (3, 6, "contact_made"),
                                                         (6, 10, "contact_made"), (10, 12, "contact_broken")]
    assert subs[0].goal == [tuple(sorted(A))]
    assert subs[1].goal == sorted([tuple(sorted(A)), tuple(sorted(B))])
    assert (subs[2].src, subs[2].dst) == tuple(sorted(B))


def test_a_one_frame_flicker_does_not_split_the_video():
    sets = [frozenset({A})] * 4 + [frozenset()] + [frozenset({A})] * 4
    assert debounce(sets, 2) == [frozenset({A})] * 9
    assert len(split_subtasks(sets, {}, 2)) == 1


def test_boundary_error_is_the_mean_distance_to_the_nearest_estimate():
    assert boundary_error([3, 9], [2, 10, 14]) == (1 + 1 + 5) / 3
    assert boundary_error([], []) is None
