import numpy as np
import pytest

from dpso_robot.swarm_metrics import diversity, expected_neighbours


def test_diversity_three_points():
    x = np.array([[0.0, 0.0], [3.0, 0.0], [0.0, 4.0]])
    # pair distances 3, 4, 5; each counted twice over n(n-1) = 6 ordered pairs
    assert np.isclose(diversity(x), (2 * (3 + 4 + 5)) / 6)
    assert diversity(x[:1]) == 0.0


def _monte_carlo(r, trials=20000, n=10, size=3.0, seed=11):
    rng = np.random.default_rng(seed)
    p = rng.uniform(0, size, (trials, n, 2))
    d = np.linalg.norm(p[:, :, None, :] - p[:, None, :, :], axis=-1)
    return ((d <= r).sum(axis=2) - 1).mean()


@pytest.mark.parametrize('r', [0.3, 0.8, 1.0, 1.2, 3.3, 5.0])
def test_expected_neighbours_matches_monte_carlo(r):
    assert abs(expected_neighbours(r) - _monte_carlo(r)) < 0.05


def test_expected_neighbours_closed_form_and_limits():
    # unit square: P(d <= t) = pi t^2 - 8/3 t^3 + t^4 / 2 for t <= 1
    for r in (0.3, 0.8, 1.2):
        t = r / 3.0
        exact = 9 * (np.pi * t**2 - 8 / 3 * t**3 + t**4 / 2)
        assert abs(expected_neighbours(r) - exact) < 0.01
    assert expected_neighbours(5.0) == pytest.approx(9.0)   # > diagonal 4.24 m
    assert expected_neighbours(0.8, body_radius=0.06) > expected_neighbours(0.8)
