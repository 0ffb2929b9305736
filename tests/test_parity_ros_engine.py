"""Same weights, seed and start poses: the ROS path (arena_sim + a robot process, lockstep)
and the headless engine give the same performance numbers (same code, same numbers)."""
import importlib.util
import json
import subprocess
import sys
import time

import numpy as np
import pytest

from dpso_experiments.engine import RunConfig, evaluate_fixed, run_learning
from run_files import wait_for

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
                 '-p', f'robot_id:={r}', '-p', f'robots:={robots}', '-p', 'task:=test',
                 '-p', f'final_test_repeats:={REPEATS}', '-p', 'eval_seconds:=5.0',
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


def _csv_scores(path):
    rows = path.read_text().strip().splitlines()[1:] if path.exists() else []
    return [(int(r.split(',')[2]), int(r.split(',')[3]), r.split(',')[4], float(r.split(',')[5]))
            for r in rows]


@pytest.mark.parametrize('neighborhood, compiled', [('model_b', True), ('lbest', False)])
def test_learning_run_is_the_engines_run(processes, tmp_path, neighborhood, compiled):
    """A whole lockstep learning run (arena_sim, relpos_emulator, one process per robot) gives
    every robot the engine's evaluations, score for score: the same moves, so the same
    neighbourhoods (Model B: the ranges of the same 15 Hz round) and the same bests; also with
    the simulator switching to the compiled kernels once they have loaded (compiled:=true)."""
    robots, iters = 4, 2
    cfg = RunConfig(robots=robots, particles=robots, neighborhood=neighborhood, radius=1.2,
                    iterations=iters, eval_seconds=2.0, shuffle_seconds=1.0, final=False,
                    seed=SEED)
    ref = run_learning(cfg)['evaluations']
    from dpso_robot.signing import provision_run
    keys = tmp_path / 'keys'
    keys.mkdir()
    provision_run(str(keys), robots)           # the robots sign and verify their bests
    sim = [sys.executable, '-m', 'arena_sim.sim_node', '--ros-args', '-p', f'robots:={robots}',
           '-p', f'seed:={SEED}', '-p', 'step_timeout:=10.0',   # a loaded machine: no give-up
           '-p', f'wait_for_relpos:={str(neighborhood != "lbest").lower()}',   # as scripts/run
           '-p', f'compiled:={str(compiled).lower()}']
    processes.start(sim, log_path=str(tmp_path / 'sim.log'))
    relpos = [sys.executable, '-m', 'relpos_emulator.relpos_node', '--ros-args',
              '-p', f'robots:={robots}', '-p', f'seed:={SEED}', '-p', 'relpos_range_noise:=0.0',
              '-p', 'relpos_bearing_noise_deg:=0.0', '-p', 'occlusion:=false',
              '-p', 'use_sim_time:=true']
    processes.start(relpos, log_path=str(tmp_path / 'relpos.log'))
    for r in range(robots):
        robot = [sys.executable, '-m', 'dpso_robot.robot_node', '--ros-args',
                 '-p', f'robot_id:={r}', '-p', f'robots:={robots}', '-p', f'particles:={robots}',
                 '-p', f'iterations:={iters}', '-p', 'eval_seconds:=2.0',
                 '-p', 'shuffle_seconds:=1.0', '-p', f'neighborhood:={neighborhood}',
                 '-p', 'radius:=1.2', '-p', 'final_select_repeats:=0', '-p', f'seed:={SEED}',
                 # a loaded machine: wait as long as it takes (a give-up changes the numbers)
                 '-p', 'lockstep_wait:=30.0', '-p', f'state_dir:={tmp_path}',
                 '-p', f'key_dir:={keys}',
                 '-r', f'__ns:=/robot_{r}']
        processes.start(robot, log_path=str(tmp_path / f'robot_{r}.log'))
    want = {r: [(e['iteration'], e['particle'], e['kind'], e['performance'])
                for e in ref if e['robot'] == r] for r in range(robots)}
    deadline = time.time() + 180
    got = {}
    while time.time() < deadline:
        got = {r: _csv_scores(tmp_path / f'evaluations_robot_{r}.csv') for r in range(robots)}
        if all(len(got[r]) >= len(want[r]) for r in range(robots)):
            break
        time.sleep(0.3)
    for r in range(robots):
        assert got[r][:len(want[r])] == want[r], (tmp_path / f'robot_{r}.log').read_text()[-1500:]
    if compiled and importlib.util.find_spec('numba'):
        log = tmp_path / 'sim.log'
        wait_for(lambda: 'stepping with the compiled kernels' in log.read_text(), 60,
                 'the switch to the kernels')


def test_thirty_robot_processes_learn_the_engines_run(ros_env, tmp_path):
    """Issue 13's large run through scripts/run's code path: 30 robot processes start on two
    cores (their discovery takes seconds, and all 30 shuffle, asking to be moved, at the same
    step) and still give the engine's numbers for the seed, with the lockstep held."""
    cfg = RunConfig(robots=30, particles=30, iterations=1, eval_seconds=5.0, final=False, seed=0)
    ref = run_learning(cfg)['history'][-1]
    cmd = [sys.executable, '-m', 'dpso_experiments.run', '--robots', '30', '--particles', '30',
           '--iterations', '1', '--eval-seconds', '5', '--skip-final', '--seed', '0',
           '--out', str(tmp_path / 'run')]
    p = subprocess.run(cmd, env=ros_env, capture_output=True, text=True, timeout=400,
                       start_new_session=True)
    assert p.returncode == 0, p.stdout[-3000:] + p.stderr[-3000:]
    s = json.loads((tmp_path / 'run' / 'summary.json').read_text())
    assert s['lockstep']['held'], s['lockstep']
    assert s['evaluations'] == 30 * 3
    assert (s['history'][-1]['best'], s['history'][-1]['mean']) == (ref['best'], ref['mean'])
