"""The run protocol (dpso_experiments.protocol): the rules both the engine and the ROS
orchestrator follow, checked against the paper's Sec. 3.1 and by hand."""
import math

import numpy as np
import pytest

from dpso_common import seeds
from dpso_experiments import protocol


def test_selection_takes_the_highest_mean_and_ties_go_to_the_lowest_id():
    assert protocol.selected({3: 0.5, 1: 0.5, 2: 0.4}) == 1
    assert protocol.selected({0: 0.1, 4: 0.9}) == 4


def test_a_final_tests_run_is_the_team_mean_of_that_repeat():
    # 2 repeats x 2 robots: runs 0.3 and 0.7, their mean 0.5, standard error 0.2
    r = protocol.final_test_result([[0.2, 0.4], [0.6, 0.8]])
    assert r['run_means'] == pytest.approx([0.3, 0.7])
    assert r['mean'] == pytest.approx(0.5) and r['sem'] == pytest.approx(0.2)
    assert protocol.final_test_result([[0.2, 0.4]])['sem'] == 0.0     # one repeat: no spread


def test_standard_error_is_the_sample_deviation_over_root_n():
    assert protocol.standard_error([1.0, 2.0, 3.0, 4.0]) == pytest.approx(
        math.sqrt(5.0 / 3.0) / 2.0)
    cols = protocol.standard_error(np.array([[1.0, 5.0], [3.0, 5.0]]), axis=0)
    assert cols == pytest.approx([1.0, 0.0])
    assert list(protocol.standard_error(np.ones((1, 3)), axis=0)) == [0.0, 0.0, 0.0]


def test_history_row_is_best_and_mean_of_the_personal_bests():
    row = protocol.history_row(2, [0.1, 0.7, 0.4])
    assert row == {'iteration': 2, 'best': 0.7, 'mean': pytest.approx(0.4), 'diversity': None}
    d = protocol.history_row(0, [0.1, 0.2], [[0.0] * 24, [3.0] + [0.0] * 23])['diversity']
    assert d > 0.0


def test_evaluation_plan_counts_one_initial_two_per_iteration_and_the_selection():
    assert protocol.evaluation_plan(2, 4, 3, 5) == [2 * (1 + 6 + 5)] * 2
    assert protocol.evaluation_plan(10, 10, 50, 0) == [101] * 10


def test_the_final_tests_have_their_own_streams():
    assert seeds.final_test_seed(4, 'alone') == (4, 1)
    assert seeds.final_test_seed(4, 'team') == (4, 2)
    assert seeds.final_test_seed(4, '') == 4
    with pytest.raises(ValueError):
        seeds.final_test_seed(4, 'solo')
