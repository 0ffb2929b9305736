"""The distributed run through the same code path as scripts/run: real processes, real DDS."""
import json
import os
import subprocess
import sys

import pytest

ROBOTS = 4


def run_swarm(env, out, *extra, timeout=240):
    cmd = [sys.executable, '-m', 'dpso_experiments.run', '--robots', str(ROBOTS),
           '--particles', str(ROBOTS), '--iterations', '3', '--eval-seconds', '1.0',
           '--skip-final', '--seed', '5', '--out', str(out), *extra]
    p = subprocess.run(cmd, env=env, capture_output=True, text=True, timeout=timeout,
                       start_new_session=True)
    assert p.returncode == 0, p.stdout[-3000:] + p.stderr[-3000:]
    with open(os.path.join(out, 'summary.json')) as f:
        return json.load(f)


def checkpoint(out, r):
    with open(os.path.join(out, 'state', f'robot_{r}.json')) as f:
        return json.load(f)['payload']


@pytest.fixture(scope='module')
def lbest_run(tmp_path_factory, request):
    env = dict(os.environ, ROS_DOMAIN_ID=str(90 + os.getpid() % 10),
               ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST')
    out = tmp_path_factory.mktemp('lbest')
    return out, run_swarm(env, out), env


def test_run_completes_every_iteration_and_writes_its_files(lbest_run):
    out, s, _ = lbest_run
    assert s['status'] == 'completed'
    assert s['iterations_completed'] == 3
    assert [h['iteration'] for h in s['history']] == [0, 1, 2, 3]
    assert 0.0 <= s['best_performance'] <= 1.0 and len(s['best_weights']) == 24
    assert s['sim_seconds'] > 3 * 2 * (1.0 + 3.0)
    # 4 robots x (1 + 2 x 3) evaluations, all logged
    assert s['evaluations'] == ROBOTS * 7
    for f in ('evaluations.csv', 'history.csv', 'learning_curve.png', 'diversity.png'):
        assert os.path.getsize(os.path.join(out, f)) > 0
    for r in range(ROBOTS):
        assert os.path.exists(os.path.join(out, 'logs', f'robot_{r}.log'))


def test_every_robot_received_the_others_bests_over_dds(lbest_run):
    out, _, _ = lbest_run
    for r in range(ROBOTS):
        known = {b['particle_id']: b for b in checkpoint(out, r)['learner']['known_bests']}
        assert set(known) == set(range(ROBOTS))
        for pid, b in known.items():
            assert b['robot_id'] == pid            # one particle per robot
            assert b['iteration'] >= 2             # heard during the last iterations


def test_lbest_and_small_radius_model_b_form_different_neighbourhoods(lbest_run, tmp_path):
    out, _, env = lbest_run
    for r in range(ROBOTS):
        used = checkpoint(out, r)['neighbourhoods'][str(r)]
        assert used == sorted({(r - 1) % ROBOTS, r, (r + 1) % ROBOTS})
    out_b = tmp_path / 'model_b'
    run_swarm(env, out_b, '--neighborhood', 'model_b', '--radius', '0.01')
    for r in range(ROBOTS):
        # nobody within 1 cm (bodies are 12 cm wide): the particle is its own neighbourhood
        assert checkpoint(out_b, r)['neighbourhoods'][str(r)] == [r]


def test_a_restarted_robot_resumes_from_its_own_checkpoint(lbest_run, processes):
    out, _, env = lbest_run
    saved = checkpoint(out, 2)
    exe = [sys.executable, '-m', 'dpso_robot.robot_node', '--ros-args', '-p', 'robot_id:=2',
           '-p', f'robots:={ROBOTS}', '-p', f'swarm_size:={ROBOTS}', '-p', 'iterations:=3',
           '-p', f'state_dir:={out / "state"}', '-r', '__ns:=/robot_2']
    p = processes.start(exe, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    text = processes.read_until(p, 'resumed from checkpoint')
    assert f"resumed from checkpoint at iteration {saved['learner']['iteration']}" in text, text
    assert saved['learner']['iteration'] == 3
