"""A distributed run on separate hosts over a network that misbehaves as WiFi does: scripts/run
(the monitor) on one network namespace, the simulator, the relative-positioning emulator and each
robot on their own (netns.Network, `--prefix 'ip netns exec ..._{name}'`), DDS discovery by
multicast across the bridge (ROS_AUTOMATIC_DISCOVERY_RANGE=SUBNET), every link rate-limited
(tbf: it queues, then drops) and, optionally, one robot's link cut for a few seconds in the
middle of one of its evaluations and brought back. Real time by default, as deployed
(docs/DRIVER.md says what lockstep does across hosts).

Used by tests/test_multihost.py (small) and `scripts/bench multihost` (bench_multihost.py)."""
import csv
import json
import os
import subprocess
import sys
import threading
import time
from dataclasses import asdict, dataclass, field, replace

from . import netns
from .run_nodes import set_aside_earlier_run

SAMPLE_PERIOD = 2.0     # [s] between samples of the links' drop counters


@dataclass
class Scenario:
    robots: int = 4
    iterations: int = 3
    eval_seconds: float = 6.0
    shuffle_seconds: float = 3.0
    neighborhood: str = 'model_a'          # the robots read relative positions: emulator runs
    seed: int = 5
    mode: str = 'realtime'                 # scripts/run --mode (deployment: real time)
    step_timeout: float = 1.0              # lockstep: a robot cut off is driven as stopped
    cmd_timeout: float = 1.0               # realtime: the same, after 1 s without commands
    # [bit/s] per host (a host not named: no limit); tbf bucket and queue [bytes]
    rates: dict = field(default_factory=dict)
    # [bit/s] per host from the end of the first evaluation on (congestion while learning)
    learning_rates: dict = field(default_factory=dict)
    burst: int = 3000
    queue: int = 10000
    cut_robot: int = -1                    # -1: no cut
    cut_after: int = 2                     # the cut falls in the robot's evaluation cut_after + 1
    cut_into: float = 1.0                  # [s] into that evaluation (after its shuffle)
    cut_seconds: float = 4.0               # [s] the link stays down
    timeout: float = 600.0                 # [s] the whole run

    def hosts(self):
        return (['monitor', 'arena_sim'] + (['relpos_emulator'] if self.neighborhood != 'lbest'
                                            else []) + [f'robot_{r}' for r in range(self.robots)])


def lossy(scn, robot_rate=256_000, congested_rate=112_000, cut_robot=1, cut_seconds=4.0):
    """scn over a network like a busy WiFi: every link rate-limited from the start (robot_rate
    [bit/s] per robot and the monitor, the simulator robots / 2 times that, the emulator 3/8
    robots times: above what each carries while learning, below what DDS discovery sends at
    start), the robots' links at congested_rate and the simulator's at half its rate from the
    first finished evaluation on, and robot cut_robot's link cut for cut_seconds, from a sixth
    into its third evaluation."""
    robots = [f'robot_{r}' for r in range(scn.robots)]
    rates = dict(monitor=robot_rate, arena_sim=robot_rate * scn.robots // 2,
                 **{h: robot_rate for h in robots})
    if scn.neighborhood != 'lbest':
        rates['relpos_emulator'] = robot_rate * scn.robots * 3 // 8
    congested = dict(arena_sim=rates['arena_sim'] // 2, **{h: congested_rate for h in robots})
    return replace(scn, rates=rates, learning_rates=congested, cut_robot=cut_robot,
                   cut_after=2, cut_into=scn.eval_seconds / 6, cut_seconds=cut_seconds)


def _evaluations_done(out, robot):
    try:
        with open(os.path.join(out, 'state', f'evaluations_robot_{robot}.csv')) as f:
            return max(0, sum(1 for _ in csv.reader(f)) - 1)
    except OSError:
        return 0


def _congest(net, scn, out, t0, record, stop):
    """learning_rates from the first finished evaluation of any robot on."""
    while not any(_evaluations_done(out, r) for r in range(scn.robots)):
        if stop.wait(0.05):
            return
    for host, rate in scn.learning_rates.items():
        net.limit(host, rate, scn.burst, scn.queue)
    record['at'] = time.monotonic() - t0


def _cutter(net, scn, out, t0, record, stop):
    """Cuts robot cut_robot's link cut_into s into its evaluation cut_after + 1 (that is, after
    its cut_after-th evaluation and the shuffle after it) for cut_seconds."""
    host = f'robot_{scn.cut_robot}'
    while _evaluations_done(out, scn.cut_robot) < scn.cut_after:
        if stop.wait(0.05):
            return
    if stop.wait(scn.shuffle_seconds + scn.cut_into):
        return
    record['start'] = time.monotonic() - t0
    record['evaluations_done'] = _evaluations_done(out, scn.cut_robot)
    net.cut(host)
    try:
        stop.wait(scn.cut_seconds)
    finally:
        net.restore(host)
        record['end'] = time.monotonic() - t0


def _sampler(net, hosts, t0, samples, stop, period):
    """Every period s: (s from the start, {host: (up drops, down drops, up bytes, down bytes)}):
    the tbfs' drops, the links' bytes sent."""
    while not stop.wait(period):
        row = {}
        for h in hosts:
            try:
                st = net.stats(h)
            except netns.NetnsError:        # a host going away at the end
                return
            row[h] = (st['up']['drops'], st['down']['drops'], st['up']['link_bytes'],
                      st['down']['link_bytes'])
        samples.append((round(time.monotonic() - t0, 1), row))


def _gap_restarts(out, robot):
    """How often the robot discarded an evaluation for missing readings (its log)."""
    try:
        with open(os.path.join(out, 'logs', f'robot_{robot}.log')) as f:
            return sum('sensor data missing' in line for line in f)
    except OSError:
        return 0


def run(scn, out, env, tag):
    """One run; returns {'returncode', 'summary', 'links': {host: tbf and link counters},
    'cut': {start, end [s from the run's start], evaluations_done}, 'gap_restarts': {robot: n},
    'timeline': [(s, {host: (up, down drops, up, down bytes)})], 'congestion': {at},
    'wall_seconds'}. env: the processes' environment (its own ROS_DOMAIN_ID); tag: unique
    names (it must start with this process's pid). Every process, namespace and link goes
    when it returns, also on failure."""
    env = dict(env, ROS_AUTOMATIC_DISCOVERY_RANGE='SUBNET', PYTHONUNBUFFERED='1')
    env.pop('ROS_STATIC_PEERS', None)
    net = netns.Network(tag, scn.hosts())
    set_aside_earlier_run(out)                 # before run.log: scripts/run would move it too
    os.makedirs(out, exist_ok=True)
    result = dict(scenario=asdict(scn), cut={})
    with net:
        for host, rate in scn.rates.items():
            net.limit(host, rate, scn.burst, scn.queue)
        cmd = net.prefix('monitor') + [
            sys.executable, '-m', 'dpso_experiments.run', '--robots', str(scn.robots),
            '--particles', str(scn.robots), '--iterations', str(scn.iterations),
            '--eval-seconds', str(scn.eval_seconds), '--shuffle-seconds',
            str(scn.shuffle_seconds), '--neighborhood', scn.neighborhood, '--seed',
            str(scn.seed), '--skip-final', '--mode', scn.mode, '--realtime-factor', '1',
            '--step-timeout', str(scn.step_timeout), '--cmd-timeout', str(scn.cmd_timeout),
            '--timeout', str(scn.timeout), '--prefix', net.prefix_template(), '--out', out]
        t0 = time.monotonic()
        stop = threading.Event()
        with open(os.path.join(out, 'run.log'), 'w') as log:
            p = subprocess.Popen(cmd, env=env, stdout=log, stderr=subprocess.STDOUT,
                                 stdin=subprocess.DEVNULL, start_new_session=True)
        result['timeline'] = []
        threads = [threading.Thread(target=_sampler, daemon=True, args=(
            net, scn.hosts(), t0, result['timeline'], stop, SAMPLE_PERIOD))]
        result['congestion'] = {}
        if scn.learning_rates:
            threads.append(threading.Thread(target=_congest, daemon=True, args=(
                net, scn, out, t0, result['congestion'], stop)))
        if scn.cut_robot >= 0:
            threads.append(threading.Thread(target=_cutter, daemon=True,
                                            args=(net, scn, out, t0, result['cut'], stop)))
        for t in threads:
            t.start()
        try:
            result['returncode'] = p.wait(timeout=scn.timeout + 30)
        except subprocess.TimeoutExpired:
            result['returncode'] = None
        finally:
            stop.set()
            for t in threads:
                t.join(timeout=scn.cut_seconds + 5)
            result['wall_seconds'] = time.monotonic() - t0
            result['links'] = {h: net.stats(h) for h in scn.hosts()}
    try:
        with open(os.path.join(out, 'summary.json')) as f:
            result['summary'] = json.load(f)
    except (OSError, ValueError):
        result['summary'] = None
    result['gap_restarts'] = {r: _gap_restarts(out, r) for r in range(scn.robots)}
    return result
