import json
import os

import numpy as np
import pytest

from dpso_robot.learner import RobotLearner
from dpso_robot.pso import PsoParams
from dpso_robot.state import (CorruptStateError, load_latest_good, load_state, save_snapshot,
                              save_state, snapshot)


def learner_dict(seed):
    L = RobotLearner(0, [0, 1], PsoParams(), 'lbest', 0.0, np.random.default_rng(seed))
    for e in L.plan():
        L.record(e, 1 / 3)
    L.finish_evaluations()
    return L.to_dict()


def test_save_load_round_trip_and_prev(tmp_path):
    path = tmp_path / 'robot_0.json'
    d1, d2 = learner_dict(1), learner_dict(2)
    save_state(path, d1)
    assert load_state(path) == d1
    assert json.loads(path.read_text())['format'] == 'dpso-state/1'
    save_state(path, d2)
    assert load_state(path) == d2
    assert load_state(str(path) + '.prev') == d1
    assert [f for f in os.listdir(tmp_path) if f.endswith('.tmp')] == []
    L = RobotLearner.from_dict(load_state(path), np.random.default_rng(0))
    assert L.to_dict() == d2


def test_a_snapshot_is_the_state_when_taken(tmp_path):
    """A node writes its checkpoint on its background writer while learning goes on: the file
    holds the state as it was when the snapshot was taken, not what the lists became since."""
    path = tmp_path / 'robot_0.json'
    d = learner_dict(1)
    canon = snapshot(d)
    kept = json.loads(json.dumps(d))
    d['scores'].append([1, 'move', 0.5])
    d['particles'][0]['position'][0] = 9.0
    save_snapshot(path, canon)
    assert load_state(path) == kept != d
    with pytest.raises(ValueError):
        snapshot(dict(d, radius=float('nan')))


def test_truncated_file_falls_back_to_prev(tmp_path):
    path = tmp_path / 's.json'
    d1, d2 = learner_dict(1), learner_dict(2)
    save_state(path, d1)
    save_state(path, d2)
    raw = path.read_bytes()
    path.write_bytes(raw[: len(raw) // 2])
    with pytest.raises(CorruptStateError):
        load_state(path)
    got, problems = load_latest_good(path)
    assert got == d1 and len(problems) == 1
    # a corrupt current file never overwrites the good .prev
    save_state(path, d2)
    assert load_state(str(path) + '.prev') == d1 and load_state(path) == d2


def test_bit_flip_detected(tmp_path):
    path = tmp_path / 's.json'
    d1 = learner_dict(1)
    save_state(path, d1)
    save_state(path, learner_dict(3))
    raw = bytearray(path.read_bytes())
    i = raw.index(b'"performance":') + len(b'"performance":') + 3   # inside a digit run
    raw[i] ^= 0x01
    path.write_bytes(bytes(raw))
    with pytest.raises(CorruptStateError):
        load_state(path)
    got, problems = load_latest_good(path)
    assert got == d1 and problems


def test_nothing_good(tmp_path):
    got, problems = load_latest_good(tmp_path / 'none.json')
    assert got is None and len(problems) == 2
    (tmp_path / 'x.json').write_text('{"format": "other"}')
    with pytest.raises(CorruptStateError):
        load_state(tmp_path / 'x.json')


def test_a_checkpoint_with_the_old_names_resumes_the_same_learner():
    """Checkpoints written before the names followed the paper (params 'swarm_size', the
    learner's 'neighbourhood') still resume: to the same learner, saved under the new names."""
    d = learner_dict(3)
    old = json.loads(json.dumps(d))
    old['params']['swarm_size'] = old['params'].pop('particles')
    old['neighbourhood'] = old.pop('neighborhood')
    L = RobotLearner.from_dict(old, np.random.default_rng(0))
    assert L.to_dict() == d and L.params.particles == 10 and L.neighborhood == 'lbest'
