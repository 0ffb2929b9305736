import pytest

from dpso_robot.neighborhood import best_of, lbest, model_a, model_b


def test_ring_wraps_at_both_ends():
    assert lbest(0, 10) == [9, 1]
    assert lbest(9, 10) == [8, 0]
    assert lbest(4, 10) == [3, 5]
    assert lbest(1, 2) == [0]
    assert lbest(0, 1) == []


def test_model_a_closest_with_ties():
    assert model_a({3: 0.5, 1: 0.2, 7: 0.9}) == [1, 3]
    assert model_a({5: 0.4, 2: 0.4, 8: 0.4, 1: 1.0}) == [2, 5]
    assert model_a({4: 1.0, 6: 0.3}, k=2) == [6, 4]
    assert model_a({4: 1.0}) == [4]
    assert model_a({}) == []


def test_model_b_radius_and_nobody_in_range():
    assert model_b({3: 1.2, 1: 1.3, 2: 0.1}, 1.2) == [2, 3]
    assert model_b({3: 1.5, 1: 3.0}, 1.2) == []
    # caller adds itself: nobody in range -> own particle is the neighbourhood best
    own = {0: ([0.0], 0.1)}
    cand = dict(own)
    cand.update({j: ([1.0], 0.9) for j in model_b({3: 1.5}, 1.2)})
    assert best_of(cand) == 0


def test_best_of_ties_lowest_id():
    assert best_of({4: (None, 0.5), 2: (None, 0.5), 9: (None, 0.1)}) == 2
    assert best_of({4: (None, 0.6), 2: (None, 0.5)}) == 4
    with pytest.raises(ValueError):
        best_of({})
