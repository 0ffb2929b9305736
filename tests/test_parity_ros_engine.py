"""Same weights, seed and start poses: the ROS path (arena_sim + a robot process, lockstep)
and the headless engine give the same performance numbers (same code, same numbers)."""
import sys
import time

import numpy as np
import pytest

from dpso_experiments.engine import evaluate_fixed

SEED = 11
REPEATS = 3


def weights():
    # a plausible avoider: forward bias, front sensors push the wheels apart
    w = np.zeros(24)
    w[9] = w[19] = 2.0
    w[2], w[3], w[4], w[5] = 3.0, 6.0, -6.0, -3.0        # left neuron
    w[12], w[13], w[14], w[15] = -3.0, -6.0, 6.0, 3.0    # right neuron
    w[20] = w[23] = 0.5
    return w


@pytest.mark.parametrize('shuffle', ['random_walk', 'reposition'])
def test_ros_path_and_engine_score_identically(processes, tmp_path, shuffle):
    w = weights()
    expected = evaluate_fixed(w, SEED, 1, REPEATS, shuffle=shuffle, eval_seconds=5.0)['scores']
    sim = [sys.executable, '-m', 'arena_sim.sim_node', '--ros-args', '-p', 'robots:=1',
           '-p', f'seed:={SEED}']
    robot = [sys.executable, '-m', 'dpso_robot.robot_node', '--ros-args', '-p', 'robot_id:=0',
             '-p', 'robots:=1', '-p', 'mode:=test', '-p', f'test_repeats:={REPEATS}',
             '-p', 'eval_seconds:=5.0', '-p', f'shuffle:={shuffle}', '-p', f'seed:={SEED}',
             '-p', 'test_weights:=[' + ','.join(repr(float(x)) for x in w) + ']',
             '-p', f'state_dir:={tmp_path}', '-r', '__ns:=/robot_0']
    processes.start(sim, log_path=str(tmp_path / 'sim.log'))
    processes.start(robot, log_path=str(tmp_path / 'robot.log'))
    csv_path = tmp_path / 'evaluations_robot_0.csv'
    deadline = time.time() + 90
    rows = []
    while time.time() < deadline:
        if csv_path.exists():
            rows = csv_path.read_text().strip().splitlines()[1:]
            if len(rows) >= REPEATS:
                break
        time.sleep(0.2)
    got = [float(r.split(',')[-1]) for r in rows]
    assert len(got) == REPEATS, (tmp_path / 'robot.log').read_text()[-2000:]
    assert got == [s[0] for s in expected]
