"""Robots on separate hosts (issue 14): scripts/run, the simulator, the relative-positioning
emulator and each of four robots in network namespaces of their own, joined by a bridge, DDS
discovering by multicast across it (SUBNET, the test's own ROS_DOMAIN_ID), in real time. The
same configuration runs twice: over clean links, and over links rate-limited until they queue
and drop (tighter once learning runs) with robot 1's link cut for 4 s in the middle of the third
of its five evaluations. Learning must complete every iteration and evaluation in both, and
learn what the headless engine learns for this configuration, within its run-to-run noise
(the spread of 200 engine runs).

The longer version with its figures: scripts/bench multihost (dpso_experiments.bench_multihost).
"""
import json
import os
import subprocess
import sys
import time

import numpy as np
import pytest

from dpso_experiments import engine, multihost, netns, protocol

WHY = netns.unavailable()
pytestmark = pytest.mark.skipif(bool(WHY), reason=f'network namespaces cannot be made: {WHY}')

CONFIG = dict(robots=4, iterations=2, eval_seconds=6.0, neighborhood='model_a', seed=5)
CUT_ROBOT, CUT_SECONDS = 1, 4.0
IR_BYTES = 9 * 4          # nine float32 readings: the least an IrProximity message carries
NOISE_RUNS = 200          # engine runs of the configuration: the run-to-run noise (10 s)


def engine_spread():
    """(NOISE_RUNS, 2): the last iteration's best and mean personal-best performance of
    NOISE_RUNS engine seeds of the configuration."""
    cfgs = [engine.RunConfig(robots=CONFIG['robots'], particles=CONFIG['robots'],
                             iterations=CONFIG['iterations'],
                             eval_seconds=CONFIG['eval_seconds'],
                             neighborhood=CONFIG['neighborhood'], final=False, seed=s)
            for s in range(100, 100 + NOISE_RUNS)]
    return np.array([[o['history'][-1]['best'], o['history'][-1]['mean']]
                     for o in engine.run_batch(cfgs)])


def our_namespaces(tag):
    names = subprocess.run(['ip', 'netns', 'list'], capture_output=True, text=True).stdout
    return [n for n in names.split() if n.startswith(f'{netns.PREFIX}{tag}')]


UDP_COUNT = """
import socket, sys, time
r = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
r.bind(('', 9999))
r.settimeout(0.5)
n = 0
try:
    while True:
        r.recv(2000)
        n += 1
except socket.timeout:
    print(n)
"""
UDP_SEND = """
import socket, sys
s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
for _ in range(int(sys.argv[2])):
    try:
        s.sendto(b'x' * 1000, (sys.argv[1], 9999))
    except OSError:
        pass
"""


def datagrams(net, src, dst, count):
    """Datagrams of 1000 bytes sent from src to dst in one burst, and how many arrived."""
    rx = subprocess.Popen(net.prefix(dst) + [sys.executable, '-c', UDP_COUNT],
                          stdout=subprocess.PIPE, text=True)
    time.sleep(0.3)
    subprocess.run(net.prefix(src) + [sys.executable, '-c', UDP_SEND, net.address(dst),
                                      str(count)], check=True, timeout=30)
    return int(rx.communicate(timeout=30)[0])


def test_links_limit_cut_and_restore_and_every_namespace_goes():
    tag = f'{os.getpid()}n'
    try:
        with netns.Network(tag, ['a', 'b']) as net:
            assert datagrams(net, 'a', 'b', 50) == 50
            net.cut('b')
            assert datagrams(net, 'a', 'b', 50) == 0
            net.restore('b')
            assert datagrams(net, 'a', 'b', 50) == 50
            # 100 kbit/s, a 3000-byte queue: a burst of 50 kB mostly drops, and tc says so
            net.limit('a', 100_000, 1500, 3000)
            got = datagrams(net, 'a', 'b', 50)
            up = net.stats('a')['up']
            assert got < 10 and up['drops'] >= 50 - got - 3, (got, up)
            assert up['qdisc'] == 'tbf'
            raise KeyError('a failure inside')
    except KeyError:
        pass
    assert our_namespaces(tag) == []
    # a namespace left by a process that is gone is removed; a live one's is not
    dead = f'{netns.PREFIX}4194999_x'
    subprocess.run(['ip', 'netns', 'add', dead], check=True)
    with netns.Network(f'{os.getpid()}m', ['a']) as net:
        netns.remove_stale()
        names = subprocess.run(['ip', 'netns', 'list'], capture_output=True, text=True).stdout
        assert dead not in names and net.ns('a') in names


def check_learning(result, label):
    s = result['summary']
    assert result['returncode'] == 0 and s is not None, f'{label}: {result["returncode"]}'
    assert s['status'] == 'completed', (label, s['status'])
    assert s['iterations_completed'] == CONFIG['iterations'], label
    assert [h['iteration'] for h in s['history']] == list(range(CONFIG['iterations'] + 1))
    plan = protocol.evaluation_plan(CONFIG['robots'], CONFIG['robots'], CONFIG['iterations'])
    assert s['evaluations'] == sum(plan), (label, s['evaluations'])
    return s['history'][-1]


def test_learning_over_a_lossy_network_with_a_cut_link(tmp_path, ros_env):
    netns.remove_stale()
    tag = str(os.getpid())
    clean = multihost.run(multihost.Scenario(**CONFIG), str(tmp_path / 'clean'), ros_env,
                          tag + 'c')
    assert our_namespaces(tag + 'c') == []
    # links rate-limited: 256 kbit/s a robot, 512 the simulator, 384 the emulator, the robots
    # at 112 and the simulator at 256 once learning runs (a robot's link carries about 90
    # kbit/s down then, the simulator's 200 up; discovery at start sends more)
    lossy = multihost.lossy(multihost.Scenario(**CONFIG), 256_000, 112_000, CUT_ROBOT,
                            CUT_SECONDS)
    faulty = multihost.run(lossy, str(tmp_path / 'faulty'), ros_env, tag + 'f')
    assert our_namespaces(tag + 'f') == []       # every namespace, veth and bridge is gone
    (tmp_path / 'multihost.json').write_text(json.dumps(dict(clean=clean, faulty=faulty)))

    # the traffic went over the links: the simulator's carried every robot's readings
    steps = faulty['summary']['sim_seconds'] / 0.064
    assert faulty['links']['arena_sim']['up']['bytes'] > CONFIG['robots'] * steps * IR_BYTES
    # the limits bit: every rate-limited link queued, and the network dropped packets
    for host in lossy.rates:
        assert faulty['links'][host]['up']['overlimits'] > 0, host
    drops = sum(faulty['links'][h][d]['drops'] for h in lossy.rates for d in ('up', 'down'))
    assert drops > 100, faulty['links']
    assert faulty['congestion']['at'] < faulty['cut']['start']
    # the cut came in the middle of robot 1's third evaluation and lasted its 4 s
    cut = faulty['cut']
    assert cut['evaluations_done'] == 2
    assert cut['end'] - cut['start'] >= CUT_SECONDS
    assert faulty['gap_restarts'][CUT_ROBOT] >= 1    # it lost that evaluation's readings

    # learning completed every iteration, every evaluation, on both networks ...
    last = {label: check_learning(r, label) for label, r in (('clean', clean),
                                                              ('faulty', faulty))}
    # ... and learned what the engine learns for this configuration, within its noise. After
    # two iterations that noise is far from normal (best: median 0.93, but 5 % of engine runs
    # below 0.53, the lowest 0.29), so the bounds are the engine runs' own: each run at least
    # as good as 199 in 200 of them, and the two runs no further apart than 199 in 200 pairs.
    spread = engine_spread()
    floor = np.percentile(spread, 0.5, axis=0)
    for label, h in last.items():
        for k, what in enumerate(('best', 'mean')):
            assert h[what] >= floor[k], (label, what, h[what], floor[k])
    b = spread[:, 0]
    apart = np.percentile(np.abs(b[:, None] - b[None, :])[np.triu_indices(len(b), 1)], 99.5)
    assert abs(last['faulty']['best'] - last['clean']['best']) <= apart, apart
