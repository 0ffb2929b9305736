"""The distributed run through the same code path as scripts/run: real processes, real DDS."""
import collections
import csv
import json
import os
import signal
import subprocess
import sys
import time

import numpy as np
import pytest

from run_files import wait_for
from dpso_experiments import run_nodes

ROBOTS = 4


def run_swarm(env, out, *extra, timeout=240, robots=ROBOTS, iterations=3, final=False):
    cmd = [sys.executable, '-m', 'dpso_experiments.run', '--robots', str(robots),
           '--particles', str(robots), '--iterations', str(iterations), '--eval-seconds', '1.0',
           *([] if final else ['--skip-final']), '--seed', '5', '--out', str(out), *extra]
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


def test_a_robot_paused_past_step_timeout_breaks_the_lockstep_and_the_run_says_so(
        ros_env, tmp_path, processes):
    """The simulator stops waiting for a robot that has not answered for step_timeout (wall
    s): the run goes on and completes, no longer its seed's run, and says so. (While it runs:
    its robots are on the CPUs run_nodes.robot_cpus gives them.)"""
    out = tmp_path / 'paused'
    cmd = [sys.executable, '-m', 'dpso_experiments.run', '--robots', '2', '--particles', '2',
           '--iterations', '3', '--eval-seconds', '10', '--skip-final', '--seed', '5',
           '--step-timeout', '0.3', '--out', str(out)]
    p = processes.start(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    log = out / 'logs' / 'arena_sim.log'
    wait_for(lambda: log.exists() and 'starting lockstep' in log.read_text(), 60, 'the start', p)
    pids = json.loads((out / 'pids.json').read_text())
    for r in range(2):      # pin_robots: robot r on CPU r mod N, each of its threads
        want = set(run_nodes.robot_cpus({'pin_robots': True}, r))
        got = [os.sched_getaffinity(int(t)) for t in os.listdir(f"/proc/{pids[f'robot_{r}']}/task")]
        assert len(got) > 1 and all(g == want for g in got), (r, want, got)
    pid = pids['robot_1']
    os.killpg(pid, signal.SIGSTOP)
    time.sleep(1.0)
    os.killpg(pid, signal.SIGCONT)
    text, _ = p.communicate(timeout=120)
    assert p.returncode == 0, text
    s = json.loads((out / 'summary.json').read_text())
    assert s['status'] == 'completed'
    assert s['lockstep']['held'] is False and s['lockstep']['silenced'] >= 1, s['lockstep']
    assert "lockstep broken (silenced" in text and "not seed 5's repeatable run" in text, text
    assert 'silent for 0.3 s' in log.read_text()


def test_every_robot_received_the_others_bests_over_dds(lbest_run):
    out, _, _ = lbest_run
    for r in range(ROBOTS):
        known = {b['particle_id']: b for b in checkpoint(out, r)['learner']['known_bests']}
        assert set(known) == set(range(ROBOTS))
        for pid, b in known.items():
            assert b['robot_id'] == pid            # one particle per robot
            assert b['iteration'] >= 2             # heard during the last iterations


def test_lbest_and_small_radius_model_b_form_different_neighborhoods(lbest_run, tmp_path):
    out, _, env = lbest_run
    for r in range(ROBOTS):
        used = checkpoint(out, r)['neighborhoods'][str(r)]
        assert used == sorted({(r - 1) % ROBOTS, r, (r + 1) % ROBOTS})
    out_b = tmp_path / 'model_b'
    run_swarm(env, out_b, '--neighborhood', 'model_b', '--radius', '0.01')
    for r in range(ROBOTS):
        # nobody within 1 cm (bodies are 12 cm wide): the particle is its own neighbourhood
        assert checkpoint(out_b, r)['neighborhoods'][str(r)] == [r]


def test_a_restarted_robot_resumes_from_its_own_checkpoint(lbest_run, processes):
    out, _, env = lbest_run
    saved = checkpoint(out, 2)
    exe = [sys.executable, '-m', 'dpso_robot.robot_node', '--ros-args', '-p', 'robot_id:=2',
           '-p', f'robots:={ROBOTS}', '-p', f'particles:={ROBOTS}', '-p', 'iterations:=3',
           '-p', f'state_dir:={out / "state"}', '-r', '__ns:=/robot_2']
    p = processes.start(exe, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    text = processes.read_until(p, 'resumed from checkpoint')
    assert f"resumed from checkpoint at iteration {saved['learner']['iteration']}" in text, text
    assert saved['learner']['iteration'] == 3


def test_a_second_run_into_the_same_out_is_a_new_run_and_keeps_the_first(ros_env, tmp_path):
    """The robots of a new run must not resume from an earlier run's checkpoints (they did:
    the second run found every robot done and reported nothing learned): the earlier run
    moves to OUT.1, whole, and the same seed gives the same run again."""
    out = tmp_path / 'run'
    first = run_swarm(ros_env, out, robots=2, iterations=1)
    p = subprocess.run([sys.executable, '-m', 'dpso_experiments.run', '--robots', '2',
                        '--particles', '2', '--iterations', '1', '--eval-seconds', '1.0',
                        '--skip-final', '--seed', '5', '--out', str(out)], env=ros_env,
                       capture_output=True, text=True, timeout=240, start_new_session=True)
    assert p.returncode == 0, p.stdout[-3000:] + p.stderr[-3000:]
    assert f'{out} held an earlier run: moved to {out}.1' in p.stdout
    second = json.loads((out / 'summary.json').read_text())
    assert second['evaluations'] == first['evaluations'] == 2 * 3
    assert second['best_performance'] == first['best_performance'] is not None
    assert second['best_weights'] == first['best_weights']
    assert json.loads((tmp_path / 'run.1' / 'summary.json').read_text()) == first
    assert (tmp_path / 'run.1' / 'state' / 'robot_0.json').exists()


def test_the_final_protocol_runs_end_to_end_on_the_ros_path(ros_env, tmp_path):
    """scripts/run's end protocol with small repeat counts: the candidates' selection, the test
    alone and the test with the team, reported in protocol.py's one schema, from the planned
    evaluations; the tests are the engine's for the selected weights (the same seed rule)."""
    from dpso_common import seeds
    from dpso_experiments.engine import evaluate_fixed
    from dpso_experiments.protocol import evaluation_plan
    robots, select, tests = 2, 2, 2
    cfg = tmp_path / 'run.yaml'
    cfg.write_text(f'shuffle_seconds: 1.0\nfinal_select_repeats: {select}\n'
                   f'final_test_repeats: {tests}\nstep_timeout: 10.0\n')
    out = tmp_path / 'final'
    s = run_swarm(ros_env, out, '--config', str(cfg), robots=robots, iterations=1, final=True)
    f = s['final']
    assert s['status'] == 'completed'
    assert set(f) == {'best_weights', 'selected_particle', 'selection_means', 'alone_mean',
                      'alone_sem', 'team_mean', 'team_sem', 'alone_runs', 'team_runs'}
    with open(out / 'evaluations.csv') as fh:
        rows = list(csv.DictReader(fh))
    kinds = collections.Counter((r['phase'], r['kind']) for r in rows)
    assert kinds == {('learn', 'new'): robots * 2, ('learn', 'best'): robots,
                     ('learn', 'select'): robots * select, ('alone', 'fixed'): tests,
                     ('team', 'fixed'): robots * tests}
    assert sum(evaluation_plan(robots, robots, 1, select)) == robots * (3 + select)
    # the selection: each candidate's mean over its own `select` evaluations, highest wins
    sel = {}
    for r in rows:
        if r['kind'] == 'select':
            sel.setdefault(r['particle'], []).append(float(r['performance']))
    assert {p: len(v) for p, v in sel.items()} == {str(p): select for p in range(robots)}
    assert f['selection_means'] == {p: float(np.mean(v)) for p, v in sel.items()}
    assert f['selected_particle'] == int(max(sel, key=lambda p: (np.mean(sel[p]), -int(p))))
    assert s['best_weights'] == f['best_weights'] and len(f['best_weights']) == 24
    assert s['lockstep'] == {'held': True, 'silenced': 0, 'started_without': 0,
                             'started_without_obstacles': 0, 'started_without_relpos': 0,
                             'wait_timed_out': 0}       # every phase waited for every robot
    for k in ('alone', 'team'):
        runs = f[f'{k}_runs']
        assert len(runs) == tests and all(0.0 <= x <= 1.0 for x in runs)
        assert f[f'{k}_mean'] == pytest.approx(np.mean(runs), abs=1e-12)
        assert f[f'{k}_sem'] == pytest.approx(np.std(runs, ddof=1) / np.sqrt(tests), abs=1e-12)
        n = 1 if k == 'alone' else robots
        ref = evaluate_fixed(f['best_weights'], seeds.final_test_seed(5, k), n, tests,
                             eval_seconds=1.0, shuffle_seconds=1.0)
        assert runs == ref['run_means'], k
