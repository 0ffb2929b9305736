"""arena_sim node over real DDS: lockstep timing, motion, services.  A test-side rclpy agent
(in this process, on the test's private domain) answers each robot's IR readings with a
TwistStamped carrying the same stamp."""
import math
import os
import threading
import time

import numpy as np
import pytest

from dpso_experiments.swarm_run import ros_args

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
SIM = os.path.join(ROOT, 'install', 'arena_sim', 'lib', 'arena_sim', 'arena_sim')
DT_NS = 64_000_000


def ns(stamp):
    return stamp.sec * 1_000_000_000 + stamp.nanosec


class Agent:
    """Echo agent + observers, spun by a SingleThreadedExecutor in a background thread."""

    def __init__(self, n, domain, linear=0.25, poses=True):
        import rclpy
        from rclpy.executors import SingleThreadedExecutor
        from rclpy.qos import QoSProfile, QoSReliabilityPolicy, qos_profile_sensor_data
        from geometry_msgs.msg import TwistStamped
        from rosgraph_msgs.msg import Clock
        from dpso_interfaces.msg import IrProximity, TruePoses
        from dpso_interfaces.srv import RandomizePose, SetActive
        self.rclpy = rclpy
        self.ctx = rclpy.Context()
        rclpy.init(context=self.ctx, domain_id=domain)
        self.node = node = rclpy.create_node('test_agent', context=self.ctx)
        rel = QoSProfile(depth=10, reliability=QoSReliabilityPolicy.RELIABLE)
        self.n = n
        self.linear = [linear] * n
        self.answering = [True] * n
        self.drop = [0] * n                   # readings to ignore, as if lost on the way
        self.ir_stamps = [[] for _ in range(n)]
        self.first_cmd = [None] * n           # stamp of the first command with linear != 0
        self.clock = []                       # (wall, ns)
        self.poses = []                       # (wall, ns, x, y, theta, active)
        self.lock = threading.Lock()
        self.pubs = [node.create_publisher(TwistStamped, f'robot_{i}/cmd_vel', rel)
                     for i in range(n)]
        self._Twist = TwistStamped
        for i in range(n):
            node.create_subscription(IrProximity, f'robot_{i}/ir_proximity',
                                     lambda m, i=i: self._on_ir(i, m), qos_profile_sensor_data)
        node.create_subscription(Clock, '/clock', lambda m: self.clock.append(
            (time.monotonic(), ns(m.clock))), QoSProfile(depth=1000,
                                                         reliability=QoSReliabilityPolicy.RELIABLE))
        self._poses_sub = lambda: node.create_subscription(      # noqa: E731
            TruePoses, '/arena_sim/true_poses', self._on_poses, rel)
        if poses:
            self.listen_poses()
        self.randomize = node.create_client(RandomizePose, '/arena_sim/randomize_pose')
        self.set_active = node.create_client(SetActive, '/arena_sim/set_active')
        self.RandomizePose, self.SetActive = RandomizePose, SetActive
        self.ex = SingleThreadedExecutor(context=self.ctx)
        self.ex.add_node(node)
        self.thread = threading.Thread(target=self._spin, daemon=True)
        self.thread.start()

    def listen_poses(self):
        """Subscribe to the true poses (as the relative-positioning emulator does)."""
        self._poses_sub()

    def _spin(self):
        try:
            while self.ctx.ok():
                self.ex.spin_once(timeout_sec=0.1)
        except Exception:  # noqa: BLE001 - context shut down under us
            pass

    def _on_ir(self, i, m):
        self.ir_stamps[i].append(ns(m.header.stamp))
        if not self.answering[i]:
            return
        if self.drop[i]:
            self.drop[i] -= 1
            return
        out = self._Twist()
        out.header.stamp = m.header.stamp
        out.twist.linear.x = self.linear[i]
        if self.linear[i] != 0.0 and self.first_cmd[i] is None:
            self.first_cmd[i] = ns(m.header.stamp)
        self.pubs[i].publish(out)

    def _on_poses(self, m):
        self.poses.append((time.monotonic(), ns(m.header.stamp), np.array(m.x), np.array(m.y),
                           np.array(m.theta), np.array(m.active, dtype=bool)))

    def call(self, client, req, timeout=10.0):
        assert client.wait_for_service(timeout_sec=timeout), 'service not available'
        fut = client.call_async(req)
        end = time.monotonic() + timeout
        while not fut.done() and time.monotonic() < end:
            time.sleep(0.005)
        assert fut.done(), 'service call timed out'
        return fut.result()

    def wait(self, pred, timeout, what):
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            if pred():
                return
            time.sleep(0.01)
        raise AssertionError(f'timed out waiting for {what}')

    def pose_at(self, stamp_ns, timeout=10.0):
        self.wait(lambda: any(p[1] == stamp_ns for p in self.poses), timeout, f'pose {stamp_ns}')
        return next(p for p in self.poses if p[1] == stamp_ns)

    def close(self):
        self.rclpy.try_shutdown(context=self.ctx)
        self.thread.join(timeout=5)
        self.node.destroy_node()


@pytest.fixture
def agent_factory(ros_env, monkeypatch):
    monkeypatch.setenv('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    made = []

    def make(n, **kw):
        a = Agent(n, int(ros_env['ROS_DOMAIN_ID']), **kw)
        made.append(a)
        return a
    yield make
    for a in made:
        a.close()


def start_sim(processes, tmp_path, **params):
    args = [SIM] + ros_args(params)
    return processes.start(args, log_path=str(tmp_path / 'arena_sim.log'))


def log(tmp_path):
    return (tmp_path / 'arena_sim.log').read_text()[-3000:]


def test_lockstep_clock_steps_once_per_answer_and_waits_for_silent_robot(
        processes, agent_factory, tmp_path):
    timeout = 1.5
    sim = start_sim(processes, tmp_path, robots=2, seed=1, step_timeout=timeout,
                    startup_timeout=30.0)
    a = agent_factory(2)
    a.wait(lambda: len(a.clock) > 0 and a.clock[-1][1] >= 200 * DT_NS, 20, 'lockstep to run')
    # Every step is exactly one control_dt, and every robot saw every step (no step skipped).
    c = np.array([x[1] for x in a.clock])
    c = c[c > 0]
    assert np.all(np.diff(c) == DT_NS), np.unique(np.diff(c))
    for i in range(2):
        s = np.unique(np.array(a.ir_stamps[i][:150]))
        assert np.all(np.diff(s) == DT_NS), f'robot {i} readings skipped steps'

    # Robot 1 goes silent: the clock stops (at most the step in progress completes) ...
    a.answering[1] = False
    t_mute = time.monotonic()
    time.sleep(0.3)
    c1 = a.clock[-1][1]
    time.sleep(0.5)
    c2 = a.clock[-1][1]
    assert c2 == c1, f'clock advanced by {(c2 - c1) / DT_NS} steps while a robot was silent'
    # ... until step_timeout has passed; then it goes on without robot 1.
    a.wait(lambda: a.clock[-1][1] >= c2 + 50 * DT_NS, 10, 'clock to resume after step_timeout')
    resumed = next(w for w, t in a.clock if t > c2)
    assert resumed - t_mute >= 0.9 * timeout, resumed - t_mute
    c = np.array([x[1] for x in a.clock])
    assert np.all(np.diff(c[c > 0]) == DT_NS)
    # Robot 1 answers again and is waited for again (the clock keeps stepping).
    a.answering[1] = True
    c3 = a.clock[-1][1]
    a.wait(lambda: a.clock[-1][1] >= c3 + 50 * DT_NS, 10, 'clock to keep running')
    assert sim.poll() is None, log(tmp_path)
    assert 'silent' in log(tmp_path)


def test_a_lost_reading_is_sent_again_and_the_lockstep_holds(processes, agent_factory, tmp_path):
    """A robot that never got a step's reading is sent it again after 0.5 s and answers it: the
    world waits for it (no robot silenced, no step skipped) and goes on."""
    start_sim(processes, tmp_path, robots=2, seed=1, step_timeout=5.0, startup_timeout=30.0)
    a = agent_factory(2)
    a.wait(lambda: len(a.clock) > 0 and a.clock[-1][1] >= 50 * DT_NS, 20, 'lockstep to run')
    lost_from = len(a.ir_stamps[1])
    a.drop[1] = 1
    a.wait(lambda: a.clock[-1][1] >= a.clock[-2][1] and len(a.ir_stamps[1]) > lost_from + 30,
           10, 'the world to go on')
    s = np.array(a.ir_stamps[1][lost_from:])
    assert (np.diff(s) == 0).sum() == 1, 'the lost reading came exactly once more'
    assert np.all(np.diff(np.unique(s)) == DT_NS), 'no step skipped'
    c = np.array([x[1] for x in a.clock])
    assert np.all(np.diff(c[c > 0]) == DT_NS)
    walls = np.array([w for w, _ in a.clock])
    assert 0.4 < np.diff(walls).max() < 2.0          # it waited for the resent reading
    assert 'silent' not in log(tmp_path)


def test_realtime_starts_once_every_robot_answered(processes, agent_factory, tmp_path):
    """Realtime starts as lockstep does: a robot whose discovery is slow (here: it does not
    answer for 2 s) does not start behind the others; then the world keeps wall time."""
    rtf = 2.0
    start_sim(processes, tmp_path, robots=2, seed=1, mode='realtime', realtime_factor=rtf,
              startup_timeout=30.0)
    a = agent_factory(2)
    a.answering[1] = False
    a.wait(lambda: len(a.ir_stamps[0]) >= 5, 20, 'step 0 to be re-published')
    time.sleep(2.0)
    assert {t for _, t in a.clock} == {0}, 'realtime stepped before every robot answered'
    assert set(a.ir_stamps[0]) == {0}
    a.answering[1] = True
    a.wait(lambda: a.clock and a.clock[-1][1] > 0, 10, 'the world to start')
    w0, c0 = a.clock[-1]
    time.sleep(2.0)
    w1, c1 = a.clock[-1]
    assert abs((c1 - c0) * 1e-9 / (w1 - w0) / rtf - 1.0) < 0.2, ((c1 - c0) * 1e-9, w1 - w0)
    assert 'starting realtime: every robot answered' in log(tmp_path)


def test_waits_for_the_relpos_emulator_then_sends_it_step_0(processes, agent_factory, tmp_path):
    """With wait_for_relpos (Models A and B) the world does not step before someone takes the
    true poses, and the first poses it gets are step 0's: else a fast start could step past an
    emulator not yet discovered, which then measured no round and left the robots waiting at
    their first segment end."""
    start_sim(processes, tmp_path, robots=2, seed=1, wait_for_relpos=True, startup_timeout=30.0)
    a = agent_factory(2, poses=False)          # robots that answer; no emulator yet
    a.wait(lambda: len(a.ir_stamps[0]) >= 5, 20, 'step 0 to be re-published')
    time.sleep(1.5)
    assert set(a.ir_stamps[0]) == {0}, 'stepped before the emulator subscribed'
    assert 'waiting for the relative-positioning emulator' in log(tmp_path)
    a.listen_poses()
    a.wait(lambda: len(a.poses) >= 3, 10, 'poses')
    assert a.poses[0][1] == 0 and a.poses[1][1] > 0, [p[1] for p in a.poses[:3]]


def test_a_start_without_the_emulator_is_a_lockstep_break(processes, agent_factory, tmp_path):
    """startup_timeout starts the world without the emulator it waits for (wait_for_relpos);
    in lockstep that run is not its seed's, and the break is counted where summary.json reads
    it (started_without_relpos), not taken for a clean start. A missing recorder
    (wait_for_recorder) changes no number: it is logged, not counted."""
    from dpso_common.rejections import LockstepLog
    path = tmp_path / 'lockstep_arena_sim.json'
    start_sim(processes, tmp_path, robots=2, seed=1, wait_for_relpos=True, wait_for_recorder=True,
              startup_timeout=8.0, lockstep_file=str(path))
    a = agent_factory(2, poses=False)          # robots that answer; no emulator, no recorder
    a.wait(lambda: 'waiting for the recorder' in log(tmp_path), 8,
           'every robot to answer before startup_timeout')
    a.wait(lambda: any(s > 0 for s in a.ir_stamps[0]), 20, 'the world to start anyway')
    a.wait(lambda: path.exists() and 'started_without_relpos' in LockstepLog(str(path)).counts,
           5, 'the break to be written')
    assert LockstepLog(str(path)).counts == {'started_without_relpos': 1}
    assert ('startup_timeout: starting without the recorder, the relative-positioning emulator'
            in log(tmp_path))


def _clearance(x, y, th, size):
    """Distance from (x, y) along heading th to the arena wall."""
    c, s = math.cos(th), math.sin(th)
    ts = []
    if c > 1e-9:
        ts.append((size - x) / c)
    if c < -1e-9:
        ts.append(-x / c)
    if s > 1e-9:
        ts.append((size - y) / s)
    if s < -1e-9:
        ts.append(-y / s)
    return min(ts)


def test_motion_and_services(processes, agent_factory, tmp_path):
    size = 20.0
    sim = start_sim(processes, tmp_path, robots=2, seed=2, arena_size=size, step_timeout=2.0)
    a = agent_factory(2, linear=0.0)          # robots stand still until released
    a.wait(lambda: len(a.poses) > 5 and a.poses[-1][1] > 0, 20, 'lockstep to run')
    p = a.poses[-1]
    assert np.allclose(a.poses[0][2], p[2]) and np.allclose(a.poses[0][3], p[3]), \
        'robots commanded (0, 0) moved'

    # randomize_pose moves the robot before the next step (robots are still otherwise).
    for _ in range(50):
        p = a.poses[-1]
        ok = [_clearance(p[2][i], p[3][i], p[4][i], size) > 2.0 for i in range(2)]
        if all(ok) and math.hypot(p[2][0] - p[2][1], p[3][0] - p[3][1]) > 3.0:
            break
        i = ok.index(False) if not all(ok) else 0
        before = (p[2][i], p[3][i])
        res = a.call(a.randomize, a.RandomizePose.Request(robot_id=i))
        assert res.success, res.message
        t_call = time.monotonic()
        a.wait(lambda: a.poses[-1][0] > t_call + 0.05, 5, 'poses after randomize')
        q = a.poses[-1]
        assert (q[2][i], q[3][i]) != before
        assert 0.0 < q[2][i] < size and 0.0 < q[3][i] < size
    else:
        pytest.fail('no layout with clearance found')

    # Both robots driven forward at 0.25 m/s for 64 steps: ~0.25 m/s x sim time (slip +-10 %).
    a.linear = [0.25, 0.25]
    a.wait(lambda: None not in a.first_cmd, 10, 'forward commands')
    steps = 64
    for i in range(2):
        p0 = a.pose_at(a.first_cmd[i])
        p1 = a.pose_at(a.first_cmd[i] + steps * DT_NS)
        d = math.hypot(p1[2][i] - p0[2][i], p1[3][i] - p0[3][i])
        expected = 0.25 * steps * DT_NS * 1e-9
        assert 0.85 * expected < d < 1.03 * expected, (i, d, expected)
        fwd = (p1[2][i] - p0[2][i]) * math.cos(p0[4][i]) + (p1[3][i] - p0[3][i]) * math.sin(p0[4][i])
        assert fwd > 0.8 * expected, 'robot did not move forward'

    # set_active false removes robot 1 from the arena; the sim keeps stepping without it.
    res = a.call(a.set_active, a.SetActive.Request(robot_ids=[1], active=False))
    assert res.success, res.message
    t_call = time.monotonic()
    a.wait(lambda: a.poses[-1][0] > t_call + 0.05, 5, 'poses after set_active')
    assert a.poses[-1][5].tolist() == [True, False]
    a.answering[1] = False                    # an inactive robot is not waited for
    c = a.clock[-1][1]
    a.wait(lambda: a.clock[-1][1] > c + 20 * DT_NS, 1.5, 'clock without the inactive robot')

    # Unknown ids: success=false with a message, and the node lives on.
    res = a.call(a.randomize, a.RandomizePose.Request(robot_id=7))
    assert not res.success and '7' in res.message
    res = a.call(a.set_active, a.SetActive.Request(robot_ids=[0, 9], active=False))
    assert not res.success and '9' in res.message
    t_call = time.monotonic()
    a.wait(lambda: a.poses[-1][0] > t_call + 0.05, 5, 'poses after bad requests')
    assert a.poses[-1][5].tolist() == [True, False], 'a rejected request changed something'
    c = a.clock[-1][1]
    a.wait(lambda: a.clock[-1][1] > c + 20 * DT_NS, 5, 'clock after bad requests')
    assert sim.poll() is None, log(tmp_path)
