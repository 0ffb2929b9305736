"""Relative positions buffered by stamp, going stale (dpso_robot.relpos_buffer), without ROS."""
from dpso_robot.learner import RobotLearner
from dpso_robot.pso import PsoParams
from dpso_robot.relpos_buffer import RangeBuffer

S = 10**9      # 1 s [ns]


def test_the_measurement_in_force_is_the_latest_at_or_before_the_reading():
    b = RangeBuffer(kept=32, max_age=1.0)
    b.add(1 * S, {1: 0.5})
    b.add(2 * S, {1: 0.7, 2: 2.0})
    assert b.in_force(int(1.5 * S)) == ({1: 0.5}, 0.5)
    assert b.in_force(2 * S) == ({1: 0.7, 2: 2.0}, 0.0)
    assert b.in_force(S // 2) == (None, None)         # nothing measured yet at that time


def test_a_measurement_older_than_max_age_is_stale_and_its_robots_no_neighbours():
    b = RangeBuffer(max_age=1.0)
    b.add(1 * S, {1: 0.5, 2: 0.9})
    ranges, age = b.in_force(int(2.5 * S))
    assert ranges is None and abs(age - 1.5) < 1e-9
    lr = RobotLearner(0, [0], PsoParams(particles=3), 'model_b', 1.2, None, _init=False)
    assert lr.neighborhood_of(0, b.in_force(2 * S)[0]) == [1, 2]     # 1 s old: in force
    assert lr.neighborhood_of(0, b.in_force(int(2.5 * S))[0] or {}) == []


def test_only_the_latest_are_kept_and_a_step_back_is_a_new_time_base():
    b = RangeBuffer(kept=3, max_age=1e9)
    for t in range(1, 6):
        assert b.add(t * S, {1: float(t)}) is False
    assert b.latest_at(int(2.5 * S)) is None          # 1 and 2 are gone
    assert b.latest_at(3 * S) == (3 * S, {1: 3.0})
    assert b.add(S, {1: 9.0}) is True                 # the board restarted at t = 1 s
    assert b.latest_at(5 * S) == (S, {1: 9.0})
