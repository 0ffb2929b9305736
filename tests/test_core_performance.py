import numpy as np

from dpso_robot.performance import PerformanceAccumulator, performance_of

M = 0.25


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


def test_always_in_unit_interval_even_with_slip():
    rng = np.random.default_rng(3)
    acc = PerformanceAccumulator(n=20, max_speed=M)
    for _ in range(30):
        acc.add(rng.uniform(-2 * M, 2 * M, (20, 2)), rng.uniform(-0.1, 1.1, (20, 9)))
        f = acc.performance()
        assert np.all((f >= 0) & (f <= 1))
    for _ in range(100):
        T = rng.integers(1, 20)
        f = performance_of(rng.uniform(-3 * M, 3 * M, (T, 2)), rng.uniform(-0.2, 1.2, (T, 9)))
        assert 0.0 <= f <= 1.0


def test_accumulator_matches_series_and_resets():
    rng = np.random.default_rng(4)
    acc = PerformanceAccumulator(n=3)
    assert np.array_equal(acc.performance(), np.zeros(3))
    vs, irs = rng.uniform(-M, M, (10, 3, 2)), rng.random((10, 3, 9))
    for t in range(10):
        acc.add(vs[t], irs[t])
    for k in range(3):
        assert np.isclose(acc.performance()[k], performance_of(vs[:, k], irs[:, k]))
    acc.reset(1)
    assert acc.steps.tolist() == [10, 0, 10] and acc.performance()[1] == 0.0
    acc.add(np.full((3, 2), M), np.zeros((3, 9)))
    assert acc.performance()[1] == 1.0
    acc.reset()
    assert acc.steps.tolist() == [0, 0, 0]
