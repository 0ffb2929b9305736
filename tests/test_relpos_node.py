"""relpos_emulator node over real DDS, fed with TruePoses published by the test."""
import math
import os
import threading
import time

import numpy as np
import pytest

from dpso_experiments.swarm_run import ros_args

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
RELPOS = os.path.join(ROOT, 'install', 'relpos_emulator', 'lib', 'relpos_emulator',
                      'relpos_emulator')
DT_NS = 64_000_000


class Feeder:
    def __init__(self, n, domain, listen=None):
        import rclpy
        from rclpy.executors import SingleThreadedExecutor
        from rclpy.qos import QoSProfile, QoSReliabilityPolicy
        from dpso_interfaces.msg import RelativePositions, TruePoses
        self.rclpy, self.TruePoses = rclpy, TruePoses
        self.ctx = rclpy.Context()
        rclpy.init(context=self.ctx, domain_id=domain)
        self.node = rclpy.create_node('test_feeder', context=self.ctx)
        # deep queues on both sides: a loaded machine delays the test's own thread, and what
        # the node sent must not be lost here (the node's QoS is what a robot gets)
        self.pub = self.node.create_publisher(
            TruePoses, '/arena_sim/true_poses',
            QoSProfile(depth=1000, reliability=QoSReliabilityPolicy.RELIABLE))
        self.got = [[] for _ in range(n)]
        self.RelativePositions = RelativePositions
        self.subs = {}
        self.clock_pub = None
        for i in (range(n) if listen is None else listen):
            self.listen(i)
        self.ex = SingleThreadedExecutor(context=self.ctx)
        self.ex.add_node(self.node)
        self.thread = threading.Thread(target=self._spin, daemon=True)
        self.thread.start()

    def listen(self, i):
        """Subscribe as robot i (depth 1000, best effort: the node's QoS is what a robot gets)."""
        from rclpy.qos import QoSProfile, QoSReliabilityPolicy
        self.subs[i] = self.node.create_subscription(
            self.RelativePositions, f'robot_{i}/relative_positions',
            lambda m, i=i: self.got[i].append(m),
            QoSProfile(depth=1000, reliability=QoSReliabilityPolicy.BEST_EFFORT))

    def _spin(self):
        try:
            while self.ctx.ok():
                self.ex.spin_once(timeout_sec=0.1)
        except Exception:  # noqa: BLE001
            pass

    def wait_connected(self, timeout=20.0):
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            if self.pub.get_subscription_count() > 0 and all(
                    s.get_publisher_count() > 0 for s in self.subs.values()):
                time.sleep(0.3)
                return
            time.sleep(0.05)
        raise AssertionError('relpos_emulator not discovered')

    def warm_up(self, poses, timeout=20.0):
        """Feed sim seconds 0 to 1 over and over until every robot has heard the node: its
        publishers see our subscriptions later than we see them, and it sends to a robot only
        once it sees one. Then forget what came; the next feed, going back in sim time,
        restarts the node's schedule."""
        end = time.monotonic() + timeout
        heard = lambda: all(self.got[i] for i in self.subs)     # noqa: E731
        while not heard() and time.monotonic() < end:
            feed(self, 16, poses)
        assert heard(), 'relpos_emulator did not publish to every robot'
        time.sleep(0.2)
        for g in self.got:
            g.clear()

    def clock(self, step):
        """/clock at step's sim time, as the simulator publishes it."""
        from rosgraph_msgs.msg import Clock
        if self.clock_pub is None:
            from rclpy.qos import QoSProfile, QoSReliabilityPolicy
            self.clock_pub = self.node.create_publisher(
                Clock, '/clock', QoSProfile(depth=10, reliability=QoSReliabilityPolicy.RELIABLE))
            time.sleep(1.0)             # discovery: the node's clock subscription matches it
        m = Clock()
        t = step * DT_NS
        m.clock.sec, m.clock.nanosec = t // 10**9, t % 10**9
        self.clock_pub.publish(m)

    def publish(self, step, poses, active=None, ids=None):
        m = self.TruePoses()
        t = step * DT_NS
        m.header.stamp.sec, m.header.stamp.nanosec = t // 10**9, t % 10**9
        m.header.frame_id = 'arena'
        m.arena_size, m.body_radius = 3.0, 0.06
        poses = np.asarray(poses, dtype=float)
        n = len(poses)
        m.ids = list(range(n)) if ids is None else ids
        m.x, m.y, m.theta = poses[:, 0].tolist(), poses[:, 1].tolist(), poses[:, 2].tolist()
        m.active = [True] * n if active is None else active
        self.pub.publish(m)

    def close(self):
        self.rclpy.try_shutdown(context=self.ctx)
        self.thread.join(timeout=5)
        self.node.destroy_node()


@pytest.fixture
def feeder_factory(ros_env, monkeypatch):
    monkeypatch.setenv('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    made = []

    def make(n, listen=None):
        f = Feeder(n, int(ros_env['ROS_DOMAIN_ID']), listen)
        made.append(f)
        return f
    yield make
    for f in made:
        f.close()


def start_relpos(processes, tmp_path, **params):
    args = [RELPOS] + ros_args(params)
    return processes.start(args, log_path=str(tmp_path / 'relpos.log'))


def stamp_ns(m):
    return m.header.stamp.sec * 10**9 + m.header.stamp.nanosec


def feed(f, steps, poses, first=1, wall_rate=250.0):
    for k in range(first, first + steps):
        f.publish(k, poses)
        time.sleep(1.0 / wall_rate)


LAYOUT = [(1.0, 1.0, 0.0),             # 0: sees 3 straight ahead at 0.5 m; 1 is hidden by 3
          (2.0, 1.0, math.pi / 2),     # 1: sees 3 and (not) 0 behind 3 ...
          (1.0, 2.5, -math.pi / 2),    # 2: sees 0 straight ahead at 1.5 m
          (1.5, 1.0, math.pi)]         # 3: between 0 and 1


def test_rate_is_15_hz_of_sim_time(processes, feeder_factory, tmp_path):
    relpos = start_relpos(processes, tmp_path, robots=4, seed=3)
    f = feeder_factory(4)
    f.wait_connected()
    f.warm_up(LAYOUT)
    steps = 250                                     # 16 s of sim time at 64 ms
    feed(f, steps, LAYOUT)
    time.sleep(0.5)
    assert relpos.poll() is None
    lo, hi = 2 * 10**9, 14 * 10**9                  # count over 12 sim seconds
    for i in range(4):
        stamps = sorted({stamp_ns(m) for m in f.got[i]})   # a stalled feed: a round again
        n = sum(lo <= s < hi for s in stamps)
        assert abs(n - 15 * 12) <= 12, (i, n)       # 15 +- 1 per sim second
        assert all(s % DT_NS == 0 for s in stamps), 'stamp is not a poses stamp'
        gaps = np.diff([s for s in stamps if lo <= s < hi])
        assert gaps.min() >= DT_NS and gaps.max() <= 2 * DT_NS, np.unique(gaps)


def test_ranges_and_bearings_match_geometry(processes, feeder_factory, tmp_path):
    # the real board's figures (the node's defaults are the simulated conditions': exact)
    start_relpos(processes, tmp_path, robots=4, seed=4, occlusion=True, relpos_range_noise=0.1,
                 relpos_bearing_noise_deg=3.0)
    f = feeder_factory(4)
    f.wait_connected()
    feed(f, 400, LAYOUT)
    time.sleep(0.5)
    p = np.array(LAYOUT)
    expect_seen = {0: {2, 3}, 1: {2, 3}, 2: {0, 1, 3}, 3: {0, 1, 2}}
    for i in range(4):
        msgs = f.got[i]
        assert len(msgs) > 200, (i, len(msgs))
        per = {j: ([], []) for j in range(4)}
        for m in msgs:
            assert m.robot_id == i and m.header.frame_id == f'robot_{i}/base_link'
            assert set(m.ids) == expect_seen[i], (i, list(m.ids))
            for j, r, b in zip(m.ids, m.ranges, m.bearings):
                per[j][0].append(r)
                per[j][1].append(b)
        for j in expect_seen[i]:
            dx, dy = p[j, 0] - p[i, 0], p[j, 1] - p[i, 1]
            r_true = math.hypot(dx, dy)
            b_true = math.atan2(dy, dx) - p[i, 2]
            r = np.array(per[j][0])
            b = np.angle(np.exp(1j * (np.array(per[j][1]) - b_true)))   # wrapped error
            assert abs(r.mean() / r_true - 1) < 0.03, (i, j, r.mean(), r_true)
            assert 0.07 < r.std() / r_true < 0.13, (i, j, r.std() / r_true)
            assert abs(b.mean()) < math.radians(1.0), (i, j, b.mean())
            assert math.radians(2.0) < b.std() < math.radians(4.0), (i, j, b.std())


def test_malformed_poses_do_not_kill_the_node(processes, feeder_factory, tmp_path):
    relpos = start_relpos(processes, tmp_path, robots=2, seed=5)
    f = feeder_factory(2)
    f.wait_connected()
    good = [(1.0, 1.0, 0.0), (2.0, 1.0, 0.0)]
    f.warm_up(good)         # else a robot the node sees late loses the first of the count
    m = f.TruePoses()
    m.ids, m.x, m.y, m.theta, m.active = [0, 1], [1.0], [1.0, 2.0], [0.0, 0.0], [True, True]
    f.pub.publish(m)                                   # mismatched lengths
    m = f.TruePoses()
    m.ids, m.x, m.y, m.theta, m.active = [0, 1], [1.0, float('nan')], [1.0, 2.0], [0.0, 0.0], \
        [True, True]
    m.header.stamp.sec = 1
    f.pub.publish(m)                                   # NaN
    m.ids, m.x = [0, 0], [1.0, 2.0]
    f.pub.publish(m)                                   # duplicate ids
    time.sleep(0.5)
    # (the warm-up's last round may come again: no valid poses came since)
    assert not any(stamp_ns(m) in (0, 10**9) for g in f.got for m in g), \
        'malformed poses produced measurements'
    feed(f, 50, good, first=20)
    time.sleep(0.5)
    assert relpos.poll() is None, (tmp_path / 'relpos.log').read_text()[-2000:]
    assert len(f.got[0]) >= 40 and len(f.got[1]) >= 40
    assert 'rejected' in (tmp_path / 'relpos.log').read_text()


def test_resend_only_while_no_poses_come():
    from relpos_emulator.resend import Resend
    r = Resend(0.5, now=0.0)
    assert not r.due(0.4)
    r.poses(0.4)
    assert not r.due(0.8)                    # poses 0.4 s ago: the world moves
    assert r.due(0.9) and not r.due(1.3)     # then every period while none come
    assert r.due(1.5)
    r.poses(1.6)
    assert not r.due(2.0) and r.due(2.2)


def test_a_stalled_world_gets_the_latest_round_again(processes, feeder_factory, tmp_path):
    """In lockstep the world stands still while a robot waits for the round due at its segment
    end; sent best effort, that round may be lost. While no poses come the node sends its latest
    round again, the same measurement (no new draw); while they come, every round goes once."""
    start_relpos(processes, tmp_path, robots=2, seed=6, relpos_range_noise=0.1)
    f = feeder_factory(2)
    f.wait_connected()
    good = [(1.0, 1.0, 0.0), (2.0, 1.0, 0.0)]
    f.warm_up(good)
    feed(f, 6, good)                         # rounds at steps 1 to 6; the world then waits
    time.sleep(1.3)
    last = 6 * DT_NS
    for got in f.got:
        at = [m for m in got if stamp_ns(m) == last]
        assert len(at) >= 2, [stamp_ns(m) for m in got]
        assert all(list(m.ranges) == list(at[0].ranges) and
                   list(m.bearings) == list(at[0].bearings) for m in at)
        assert len({stamp_ns(m) for m in got}) == len([m for m in got if stamp_ns(m) != last]) + 1
    for g in f.got:
        g.clear()
    feed(f, 3, good, first=7)                # the world moves on: new rounds, each once
    time.sleep(0.3)
    for got in f.got:                        # (a late resend of the old round may still come)
        stamps = [stamp_ns(m) for m in got if stamp_ns(m) != last]
        assert stamps and min(stamps) > last and len(set(stamps)) == len(stamps), stamps


def test_a_robot_heard_late_gets_the_stalled_round(processes, feeder_factory, tmp_path):
    """A robot whose subscription the node discovers only after the round was measured (it
    started late, discovery was slow) gets that round once the node resends it: in lockstep it
    would otherwise wait at its segment end for a round that never comes to it."""
    start_relpos(processes, tmp_path, robots=2, seed=6)
    f = feeder_factory(2, listen=[0])
    f.wait_connected()
    good = [(1.0, 1.0, 0.0), (2.0, 1.0, 0.0)]
    f.warm_up(good)
    feed(f, 6, good)                         # rounds at steps 1 to 6; the world then waits
    time.sleep(0.8)                          # the node has seen robot 1 not listening
    f.listen(1)
    end = time.monotonic() + 10.0
    while not f.got[1] and time.monotonic() < end:
        time.sleep(0.1)
    assert f.got[1], (tmp_path / 'relpos.log').read_text()[-2000:]
    assert {stamp_ns(m) for m in f.got[1]} == {6 * DT_NS}     # the stalled round, no new one
    assert list(f.got[1][0].ids) == [0] and f.got[1][0].robot_id == 1


def test_a_restarted_simulators_clock_ends_the_old_round(processes, feeder_factory, tmp_path):
    """The simulator restarted: its /clock, back at 0, comes before its first poses. The round
    the node kept from the old time base is no longer sent again; to the robots, already on the
    new clock, it would be a measurement from their future (relpos_future_stamp)."""
    start_relpos(processes, tmp_path, robots=2, seed=6, use_sim_time=True)
    f = feeder_factory(2)
    f.wait_connected()
    good = [(1.0, 1.0, 0.0), (2.0, 1.0, 0.0)]
    f.warm_up(good)
    f.clock(6)
    feed(f, 6, good)                         # rounds at steps 1 to 6; the world then waits
    old = 6 * DT_NS
    end = time.monotonic() + 5.0
    while not all(sum(stamp_ns(m) == old for m in g) >= 2 for g in f.got) and \
            time.monotonic() < end:
        time.sleep(0.05)
    assert all(sum(stamp_ns(m) == old for m in g) >= 2 for g in f.got), 'no resend to begin with'
    f.clock(0)                               # the simulator started again
    time.sleep(0.3)                          # a resend already on its way may still land
    for g in f.got:
        g.clear()
    time.sleep(1.5)                          # three resend periods: the world still waits
    assert f.got == [[], []], [[stamp_ns(m) for m in g] for g in f.got]
    assert 'sim time went backwards: measurement schedule restarted' in \
        (tmp_path / 'relpos.log').read_text()
