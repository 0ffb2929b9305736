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


@pytest.mark.parametrize('robots,shuffle', [(1, 'random_walk'), (1, 'reposition'),
                                            (3, 'reposition')])
def test_ros_path_and_engine_score_identically(processes, tmp_path, robots, shuffle):
    """With 3 robots repositioned at the same steps, the simulator applies the requests in robot
    id order whatever order they arrive in, as the engine does."""
    w = weights()
    expected = evaluate_fixed(w, SEED, robots, REPEATS, shuffle=shuffle,
                              eval_seconds=5.0)['scores']
    sim = [sys.executable, '-m', 'arena_sim.sim_node', '--ros-args', '-p', f'robots:={robots}',
           '-p', f'seed:={SEED}']
    processes.start(sim, log_path=str(tmp_path / 'sim.log'))
    for r in range(robots):
        robot = [sys.executable, '-m', 'dpso_robot.robot_node', '--ros-args',
                 '-p', f'robot_id:={r}', '-p', f'robots:={robots}', '-p', 'mode:=test',
                 '-p', f'test_repeats:={REPEATS}', '-p', 'eval_seconds:=5.0',
                 '-p', f'shuffle:={shuffle}', '-p', f'seed:={SEED}',
                 '-p', 'test_weights:=[' + ','.join(repr(float(x)) for x in w) + ']',
                 '-p', f'state_dir:={tmp_path}', '-r', f'__ns:=/robot_{r}']
        processes.start(robot, log_path=str(tmp_path / f'robot_{r}.log'))
    deadline = time.time() + 120
    got = {}
    while time.time() < deadline and len(got) < robots:
        for r in range(robots):
            path = tmp_path / f'evaluations_robot_{r}.csv'
            if path.exists():
                rows = path.read_text().strip().splitlines()[1:]
                if len(rows) >= REPEATS:
                    got[r] = [float(x.split(',')[-1]) for x in rows[:REPEATS]]
        time.sleep(0.2)
    assert len(got) == robots, (tmp_path / 'robot_0.log').read_text()[-2000:]
    for r in range(robots):
        assert got[r] == [row[r] for row in expected], r
