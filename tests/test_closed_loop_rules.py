"""lab.closed_loop_rules: the local place is the uncovered goal cell nearest the pick."""

import numpy as np

from lab.closed_loop_rules import R, local_place


def test_local_place_is_the_nearest_uncovered_goal_cell_and_the_pick_when_none_is_left():
    current = np.zeros((2, R, R), bool)
    goal = np.zeros((2, R, R), bool)
    current[:, 10, 10] = goal[:, 10, 10] = True  # covered: never a place
    goal[0, 10, 20] = goal[0, 30, 30] = True
    pick = np.array([10 * R + 10, 5 * R + 5])
    place = local_place(current, goal, pick, 0.0)
    assert place[0] == 10 * R + 20  # 10 cells away, the other 28
    assert place[1] == pick[1]  # the second task's goal is all covered
