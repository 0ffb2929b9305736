"""Trust (issue 15): during a run started as scripts/run starts it, a process that is no robot
floods forged, replayed, wrongly signed and oversized particle bests, evaluation records and
learning statuses. The run completes, no forged value reaches the history, summary.json or the
final protocol, and every forgery is counted under its reason, in the rejection files, in
summary.json and on /diagnostics."""
import json
import os
import stat
import sys

from run_files import counts, read_json, wait_for

ROBOTS, ITERATIONS, EVAL_S, SEED, ROUNDS = 4, 6, 2.0, 3, 3
SELECT, TESTS = 1, 2
# 2 x real time: learning lasts about 35 s of wall time, long enough for the flood
CONFIG = (f'mode: realtime\nrealtime_factor: 2.0\ncmd_timeout: 1.0\n'
          f'final_select_repeats: {SELECT}\nfinal_test_repeats: {TESTS}\n')
FORGED = 7.25


def test_forgeries_never_reach_learning_or_results(tmp_path, ros_env, processes):
    out = tmp_path / 'run'
    cfg = tmp_path / 'run.yaml'
    cfg.write_text(CONFIG)
    cmd = [sys.executable, '-m', 'dpso_experiments.run', '--config', str(cfg), '--robots',
           str(ROBOTS), '--particles', str(ROBOTS), '--iterations', str(ITERATIONS),
           '--eval-seconds', str(EVAL_S), '--seed', str(SEED), '--out', str(out)]
    with open(tmp_path / 'run.log', 'w') as log:
        run = processes.start(cmd, stdout=log)
    try:
        wait_for(lambda: all(os.path.exists(out / 'logs' / f'robot_{r}.log')
                             for r in range(ROBOTS)), 60, 'robot processes', run)
        report = tmp_path / 'forged.json'
        p = processes.start_helper('forger.py', ROBOTS, ROBOTS, ROUNDS, report, out / 'keys',
                                   log_path=str(tmp_path / 'forger.log'))
        assert p.wait(timeout=120) == 0, (tmp_path / 'forger.log').read_text()[-2000:]
        forged = read_json(report)
        expected = forged['expected']
        robots = [f'robot_{r}' for r in range(ROBOTS)]
        try:
            wait_for(lambda: all(counts(out, n) == expected[n] for n in robots), 30,
                     'rejection counts', run)
        except AssertionError:
            raise AssertionError(f'expected {expected}\ngot {[counts(out, n) for n in robots]}')
        rc = run.wait(timeout=300)
    finally:
        processes.stop_run(run)
    assert rc == 0, (tmp_path / 'run.log').read_text()[-3000:]
    s = read_json(out / 'summary.json')
    print('TRUST REPORT', json.dumps(dict(sent=forged['sent'], rejected=s['rejected'])))

    # every forgery counted under its reason, by each robot and by the monitor, nothing else
    per_receiver = {n: 3 * ROBOTS * ROUNDS for n in ('unsigned', 'bad_signature',
                                                     'wrong_sender', 'replayed', 'oversized')}
    per_receiver['bad_signature'] *= 2          # random bytes, and another run's nonce
    assert expected['monitor'] == per_receiver
    assert s['rejected']['monitor'] == expected['monitor']
    for n in robots:
        assert s['rejected'][n] == expected[n], n
        assert sum(expected[n].values()) == 6 * ROUNDS * (ROBOTS - 1)
    # ... and on /diagnostics, by every node
    diag = forged['diagnostics']
    for n, receiver in [(f'dpso_robot: {n}', n) for n in robots] + [('dpso_monitor', 'monitor')]:
        got = {k[len('rejected.'):]: int(v) for k, v in diag[n].items()
               if k.startswith('rejected.')}
        assert got == expected[receiver], n
    assert diag['arena_sim']['rejected_total'] == '0'

    # the run is the swarm's own: complete, every evaluation a robot's, no forged value
    assert s['status'] == 'completed' and s['iterations_completed'] == ITERATIONS
    assert [h['iteration'] for h in s['history']] == list(range(ITERATIONS + 1))
    assert all(h['best'] < 1.0 for h in s['history'])
    k = 1
    assert s['evaluations'] == ROBOTS * k * (1 + 2 * ITERATIONS + SELECT) + TESTS * (1 + ROBOTS)
    assert FORGED not in s['best_weights'] and FORGED not in s['final']['best_weights']
    assert set(s['final']['selection_means']) == {str(p) for p in range(ROBOTS)}
    assert all(v < 1.0 for v in s['final']['selection_means'].values())
    # the final protocol tested the selected particle's best, as its owner holds it
    sel = s['final']['selected_particle']
    owner = load_payload(out / 'state' / f'robot_{sel}.json')
    assert owner['learner']['particles'][0]['best_position'] == s['final']['best_weights']
    for r in range(ROBOTS):
        for b in load_payload(out / 'state' / f'robot_{r}.json')['learner']['known_bests']:
            assert FORGED not in b['position'] and b['robot_id'] == b['particle_id']
    rows = (out / 'evaluations.csv').read_text().splitlines()[1:]
    assert len(rows) == s['evaluations'] and not any(',1.0,' in row for row in rows)

    # keys: each robot's private, one public keyring
    for r in range(ROBOTS):
        assert stat.S_IMODE(os.stat(out / 'keys' / f'robot_{r}.key').st_mode) == 0o600


def load_payload(path):
    with open(path) as f:
        return json.load(f)['payload']


def test_a_full_disk_is_reported_and_the_robot_goes_on(tmp_path, processes):
    """The robot's evaluation log on a full disk (/dev/full): the writes fail off the control
    path, the robot logs the failures as errors and keeps evaluating."""
    import subprocess
    (tmp_path / 'evaluations_robot_0.csv').symlink_to('/dev/full')
    processes.start([sys.executable, '-m', 'arena_sim.sim_node', '--ros-args', '-p',
                     'robots:=1'], log_path=str(tmp_path / 'sim.log'))
    robot = processes.start(
        [sys.executable, '-m', 'dpso_robot.robot_node', '--ros-args', '-p', 'robot_id:=0',
         '-p', 'robots:=1', '-p', 'task:=test', '-p', 'final_test_repeats:=1000',
         '-p', 'eval_seconds:=0.5', '-p', 'shuffle_seconds:=0.1', '-p', f'state_dir:={tmp_path}',
         '-r', '__ns:=/robot_0'], stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    text = processes.read_until(robot, 'file writes failed', max_lines=200)
    assert 'file writes failed' in text and 'No space left on device' in text, text
    more = processes.read_until(robot, 'file writes failed', max_lines=200)
    assert robot.poll() is None, more
    n1, n2 = (int(t.split('file writes failed')[0].split()[-1]) for t in (text, more))
    assert n2 > n1          # still evaluating, every evaluation's row refused by the disk


def test_the_monitor_keeps_only_owners_signed_messages_and_a_bounded_number(
        tmp_path, ros_env, monkeypatch):
    """The monitor's own checks, called directly: a bounded number of records per robot and
    phase, bests only within the run's iterations, owners only, signatures verified."""
    import numpy as np
    import rclpy
    from dpso_interfaces.msg import EvaluationRecord, ParticleBest
    from dpso_experiments.monitor import SwarmMonitor
    from dpso_robot import signing
    for k in ('ROS_DOMAIN_ID', 'ROS_AUTOMATIC_DISCOVERY_RANGE'):
        monkeypatch.setenv(k, ros_env[k])
    keys = str(tmp_path / 'keys')
    signing.provision_run(keys, 2)
    s0, s1 = (signing.load_team(keys, '', r)[0] for r in (0, 1))

    def record(robot, particle):
        return EvaluationRecord(robot_id=robot, particle_id=particle, iteration=1, kind=0,
                                performance=0.5, weights=np.full(24, 0.5))

    def best(robot, particle, iteration):
        return ParticleBest(robot_id=robot, particle_id=particle, iteration=iteration,
                            performance=0.5, evaluations=1, position=np.full(24, 0.5))
    rclpy.init()
    m = SwarmMonitor(2, 2, iterations=3, key_dir=keys, max_records=3)
    try:
        for _ in range(5):
            m.on_eval(s0.sign(record(0, 0)))
        m.on_eval(s1.sign(record(1, 0)))       # robot 1 reports on robot 0's particle
        m.on_eval(s1.sign(record(0, 0)))       # robot 1 signs in robot 0's name
        m.on_eval(record(1, 1))                # unsigned
        m.on_best(s1.sign(best(1, 1, 4)))      # beyond the run's 3 iterations
        m.on_best(s1.sign(best(1, 1, 3)))
        assert m.rejected == {'too_many_records': 2, 'not_owner': 1, 'wrong_sender': 1,
                              'unsigned': 1, 'iteration_out_of_window': 1}
        assert len(m.evaluations) == 3 and list(m.bests) == [3]
    finally:
        m.destroy_node()
        rclpy.try_shutdown()
