import numpy as np
import pytest

from dpso_common.khepera import MAX_WHEEL_SPEED as M
from dpso_robot.performance import PerformanceAccumulator


def performance_of(v, ir):
    """F of one robot's evaluation: wheel speeds (T, 2) [m/s], IR readings (T, 9)."""
    acc = PerformanceAccumulator(n=1, max_speed=M)
    for t in range(len(v)):
        acc.add(np.asarray(v[t], dtype=float).reshape(1, 2), np.asarray(ir[t]).reshape(1, 9))
    return float(acc.performance()[0])


def test_straight_full_speed_no_obstacle_is_one():
    assert performance_of(np.full((50, 2), M), np.zeros((50, 9))) == 1.0
    assert performance_of(np.full((50, 2), -M), np.zeros((50, 9))) == 1.0


def test_spinning_in_place_is_zero():
    v = np.tile([M, -M], (50, 1))
    assert performance_of(v, np.zeros((50, 9))) == 0.0


def test_pinned_sensor_is_zero():
    ir = np.zeros((50, 9))
    ir[:, 5] = 1.0
    assert performance_of(np.full((50, 2), M), ir) == 0.0


def test_worked_example_time_averages():
    # half the time straight at max, half stopped; one sensor at 0.5 half the time
    v = np.array([[M, M], [0, 0], [M, 0.0], [0, 0]])
    ir = np.zeros((4, 9))
    ir[0, 2] = 0.4
    ir[1, 2] = 0.4
    ir[:, 7] = 0.1
    V = (1 + 0 + 0.5 + 0) / 4
    dv = (0 + 0 + 0.5 + 0) / 4
    i = 0.2
    assert np.isclose(performance_of(v, ir), V * (1 - np.sqrt(dv)) * (1 - i))


def test_each_steps_terms_are_capped_before_averaging():
    """REFERENCE.md: V and dv are time averages of per-step values clipped to [0, 1], and so is
    each sensor's reading (slip and noise can exceed the limits)."""
    z = np.zeros((2, 9))
    # one step at twice the cap counts as full speed, not double: V = (1 + 0) / 2
    assert performance_of(np.array([[2 * M, 2 * M], [0.0, 0.0]]), z) == 0.5
    # a turn of twice the cap is a full turn: dv = (1 + 0) / 2 with V = 1
    f = performance_of(np.array([[2 * M, -2 * M], [M, M]]), z)
    assert f == pytest.approx(1.0 - np.sqrt(0.5))
    # readings below 0 count as 0, above 1 as 1: i = (0 + 0.9) / 2 and (1 + 0.5) / 2
    ir = np.zeros((2, 9))
    ir[:, 4] = [-0.5, 0.9]
    assert performance_of(np.full((2, 2), M), ir) == pytest.approx(1.0 - 0.45)
    ir[:, 4] = [1.5, 0.5]
    assert performance_of(np.full((2, 2), M), ir) == pytest.approx(1.0 - 0.75)


def test_accumulator_robots_are_independent_and_reset():
    rng = np.random.default_rng(4)
    acc = PerformanceAccumulator(n=3)
    assert np.array_equal(acc.performance(), np.zeros(3))
    vs, irs = rng.uniform(-M, M, (10, 3, 2)), rng.random((10, 3, 9))
    for t in range(10):
        acc.add(vs[t], irs[t])
    for k in range(3):          # each robot's F is the one it has alone
        assert acc.performance()[k] == performance_of(vs[:, k], irs[:, k])
    acc.reset(1)
    assert acc.steps.tolist() == [10, 0, 10] and acc.performance()[1] == 0.0
    acc.add(np.full((3, 2), M), np.zeros((3, 9)))
    assert acc.performance()[1] == 1.0
    acc.reset()
    assert acc.steps.tolist() == [0, 0, 0]


def test_one_robot_in_floats_sums_the_batched_bits():
    """A robot node's accumulator (n = 1, plain floats) and a row of the engine's (n = 4) hold
    the same sums to the bit, with speeds beyond the maximum and readings outside [0, 1]."""
    rng = np.random.default_rng(9)
    team = 4
    batched = PerformanceAccumulator(n=team, max_speed=M)
    single = [PerformanceAccumulator(n=1, max_speed=M) for _ in range(team)]
    for t in range(500):
        v = rng.uniform(-1.5 * M, 1.5 * M, (team, 2))
        ir = rng.uniform(-0.2, 1.2, (team, 9))
        batched.add(v, ir)
        for i in range(team):
            single[i].add(v[i:i + 1], ir[i:i + 1])
    for i in range(team):
        for a, b in zip(single[i].terms(), batched.terms()):
            assert a[0] == b[i]
        assert single[i].performance()[0] == batched.performance()[i] > 0.0
