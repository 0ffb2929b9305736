"""The driver adapter (driver_adapter package, docs/DRIVER.md): a driver speaking the common ROS
conventions (Range per IR sensor in metres, Twist, JointState with its own joint names) drives the
unchanged robot node, with the native path's score for the same readings."""
import json
import math
import signal
import subprocess
import sys

import numpy as np
import pytest

from driver_adapter.collector import StepCollector
from driver_adapter.convert import check_twist, pick_wheels, range_to_proximity
from driver_adapter.watchdog import CommandWatchdog

MS = 1_000_000   # ns


# --- conversions -------------------------------------------------------------------------------
def test_range_in_metres_becomes_the_papers_linear_proximity():
    # IrProximity: 0 = nothing within range_max, 1 = touching, linear in between
    assert range_to_proximity(0.0, 0.0, 0.1) == (1.0, '')
    assert range_to_proximity(0.1, 0.0, 0.1) == (0.0, '')
    assert range_to_proximity(0.025, 0.0, 0.1)[0] == pytest.approx(0.75)
    assert range_to_proximity(0.04, 0.0, 0.08)[0] == pytest.approx(0.5)   # range_max per message


def test_range_follows_rep117():
    assert range_to_proximity(math.inf, 0.005, 0.1) == (0.0, '')      # nothing detected
    assert range_to_proximity(-math.inf, 0.005, 0.1) == (1.0, '')     # too close to measure
    assert range_to_proximity(math.nan, 0.005, 0.1) == (None, 'range_nan')
    # finite values outside [min_range, max_range] are to be discarded (sensor_msgs/Range)
    assert range_to_proximity(0.2, 0.005, 0.1) == (None, 'range_out_of_limits')
    assert range_to_proximity(0.001, 0.005, 0.1) == (None, 'range_out_of_limits')
    for lo, hi in ((0.0, 0.0), (0.0, -1.0), (0.0, math.inf), (0.2, 0.1), (-0.1, 0.1),
                   (math.nan, 0.1)):
        assert range_to_proximity(0.05, lo, hi) == (None, 'range_bad_limits'), (lo, hi)


def test_wheels_are_picked_by_name_in_any_order():
    got, bad = pick_wheels(['caster', 'r', 'l'], [], [9.0, 2.0, -1.0], [0.1, 0.2, 0.3], 'l', 'r')
    assert bad == '' and got == ([], [-1.0, 2.0], [0.3, 0.2])
    assert pick_wheels(['a', 'r'], [], [1.0, 2.0], [], 'l', 'r') == (None, 'wheel_joint_missing')
    assert pick_wheels(['l', 'r'], [], [1.0], [], 'l', 'r') == (None, 'joint_state_lengths')
    assert pick_wheels(['l', 'r', 'l'], [], [], [], 'l', 'r')[1] == 'joint_state_duplicate_names'
    assert pick_wheels(['l', 'r'], [], [math.nan, 1.0], [], 'l', 'r')[1] == \
        'joint_state_non_finite'


def test_only_finite_commands_pass():
    assert check_twist((0.1, 0, 0), (0, 0, -1.0)) == ''
    assert check_twist((math.inf, 0, 0), (0, 0, 0)) == 'cmd_non_finite'
    assert check_twist((0, 0, 0), (0, 0, math.nan)) == 'cmd_non_finite'


# --- steps from nine topics ----------------------------------------------------------------------
def feed(c, stamp, values, now, skip=()):
    out = []
    for i, v in enumerate(values):
        if i not in skip:
            steps, bad = c.add(i, stamp, v, 0.1, now)
            assert bad == ''
            out += steps
    return out


def test_a_step_leaves_when_all_nine_have_arrived_with_the_range_stamp():
    c = StepCollector(9, timeout=0.05)
    vals = [i / 10 for i in range(9)]
    out = feed(c, 1000 * MS, vals[:8], 0.0)
    assert out == []
    steps, _ = c.add(8, 1000 * MS, vals[8], 0.1, 0.001)
    assert len(steps) == 1 and steps[0].stamp == 1000 * MS
    assert steps[0].proximity == tuple(vals) and steps[0].held == ()
    assert steps[0].range_max == 0.1


def test_a_missing_sensor_holds_its_last_reading_after_the_timeout_then_the_step_drops():
    c = StepCollector(9, timeout=0.05, max_hold=2)
    feed(c, 0 * MS + 1, [0.5] * 9, 0.0)
    for k in (1, 2, 3):
        assert feed(c, k * 64 * MS, [0.1 * k] * 9, 0.1 * k, skip={4}) == []
        assert c.expire(0.1 * k + 0.01) == []          # not yet: the timeout has not passed
        (s,) = c.expire(0.1 * k + 0.06)
        if k <= 2:                                     # held: ds4 keeps its last reading
            assert s.held == (4,) and s.proximity[4] == 0.5 and s.proximity[3] == 0.1 * k
        else:                                          # held too long: dropped
            assert s.proximity is None
    # ds4 back: the step is complete again
    (s,) = feed(c, 4 * 64 * MS, [0.2] * 9, 1.0)
    assert s.proximity == (0.2,) * 9


def test_steps_leave_in_stamp_order_and_late_readings_are_rejected():
    c = StepCollector(9, timeout=0.05)
    feed(c, 64 * MS, [0.3] * 9, 0.0, skip={0})         # step 1 lacks ds0
    out = feed(c, 128 * MS, [0.4] * 9, 0.01)            # step 2 complete: step 1 goes first
    assert [s.stamp for s in out] == [64 * MS, 128 * MS]
    assert out[0].proximity is None                    # ds0 never seen: nothing to hold
    assert c.add(0, 64 * MS, 0.3, 0.1, 0.02) == ([], 'range_late')
    assert c.add(0, 128 * MS, 0.3, 0.1, 0.02) == ([], 'range_late')
    feed(c, 192 * MS, [0.5] * 9, 0.03, skip={8})
    assert c.add(3, 192 * MS, 0.5, 0.1, 0.03) == ([], 'range_duplicate')


def test_a_stamp_far_back_is_a_new_time_base():
    c = StepCollector(9, timeout=0.05, control_dt=0.064)
    feed(c, 10_000 * MS, [0.3] * 9, 0.0)
    (s,) = feed(c, 64 * MS, [0.6] * 9, 0.1)             # the driver restarted its clock
    assert s.stamp == 64 * MS and s.proximity == (0.6,) * 9


def test_stamps_within_the_tolerance_are_one_step_stamped_with_the_earliest():
    c = StepCollector(9, timeout=0.05, tolerance=0.005)
    out = []
    for i in range(9):                                 # each sensor stamped as it was read
        out += c.add(i, 64 * MS + (8 - i) * 500_000, 0.1 * i, 0.1, 0.0)[0]
    (s,) = out
    assert s.stamp == 64 * MS and s.proximity == tuple(0.1 * i for i in range(9))


def test_the_watchdog_stops_the_motors_when_commands_stop():
    w = CommandWatchdog(0.5)
    assert w.stop_due(0.0)                             # nothing commanded yet: stopped
    assert not w.stop_due(0.2)
    w.command(1.0)
    assert not any(w.stop_due(t) for t in (1.1, 1.3, 1.49))
    assert w.stop_due(1.5)                             # 0.5 s without a command
    assert not w.stop_due(1.7)
    assert w.stop_due(2.0)                             # and again while silent
    w.command(2.1)
    assert not w.stop_due(2.2)
    with pytest.raises(ValueError):
        CommandWatchdog(0.0)


# --- a whole evaluation through the adapter -------------------------------------------------------
T0, DT, MIN_R, MAX_R = 1000.0, 0.064, 0.005, 0.1
SEED, EVAL_S, SHUFFLE_S = 7, 1.0, 0.5


def _proximity(r):
    """IrProximity by its definition, from a float32 Range field, as float32 carries it."""
    r, hi = float(np.float32(r)), float(np.float32(MAX_R))
    v = 0.0 if r == math.inf else 1.0 if r == -math.inf else 1.0 - r / hi
    return float(np.float32(v))


def _plan(rng, steps):
    """Ranges per step: mostly a wall within range, some nothing (inf), some too close (-inf),
    and three faults: a NaN (rejected), an out-of-limits value (rejected), a lost message."""
    ranges = rng.uniform(MIN_R, MAX_R, (steps, 9)).astype(np.float32).astype(float).tolist()
    for k in range(steps):
        for i in rng.choice(9, 3, replace=False):
            ranges[k][i] = 'inf'
    ranges[5][2], ranges[9][6] = '-inf', '-inf'
    faults = {(12, 3): 'nan', (20, 7): 0.25, (27, 5): None}
    for (k, i), v in faults.items():
        ranges[k][i] = v
    expected, last = [], [None] * 9
    for row in ranges:
        vals = []
        for i, r in enumerate(row):
            if r is None or r == 'nan' or (r != 'inf' and r != '-inf' and float(r) > MAX_R):
                vals.append(last[i])                   # missing: its last reading is held
            else:
                vals.append(_proximity(float(r)))
        expected.append(vals)
        last = vals
    return ranges, np.array(expected)


def _native(readings, weights):
    """The robot's own computation on IrProximity readings (robot_node in test mode)."""
    from dpso_common import diff_drive, khepera, seeds
    from dpso_robot.agent import AgentConfig, FixedSchedule
    from dpso_robot.stepper import SwarmStepper
    cfg = AgentConfig(iterations=0, eval_seconds=EVAL_S, shuffle_seconds=SHUFFLE_S,
                      shuffle='random_walk', final_select_repeats=0, max_speed=khepera.MAX_WHEEL_SPEED)
    sched = FixedSchedule(weights, 3, cfg, seeds.shuffle_rng(seeds.final_test_seed(SEED, ''), 0))
    st = SwarmStepper([sched], DT, cfg.max_speed)
    twists, scores = [], []
    for row in readings:
        cmd, events, _ = st.on_readings(row[None])
        scores += [ev.data['score'] for _, ev in events if ev.kind == 'evaluated']
        twists.append([float(x) for x in diff_drive.wheels_to_twist(
            float(cmd[0, 0]), float(cmd[0, 1]), diff_drive.AXLE_LENGTH)])
    return twists, scores


def test_a_standard_driver_drives_the_unchanged_robot_node_to_the_native_score(
        tmp_path, processes):
    rng = np.random.default_rng(14)
    weights = rng.uniform(-1.0, 1.0, 24).round(6)
    # two whole evaluations (16 readings each) with their shuffles, then a few steps into the
    # third shuffle, where the commands are random wheel speeds: then the driver goes silent
    steps = 16 + 8 + 16 + 4
    ranges, readings = _plan(rng, steps)
    twists, scores = _native(readings, weights)
    assert len(scores) == 2 and twists[-1] != [0.0, 0.0]
    plan = tmp_path / 'plan.json'
    plan.write_text(json.dumps(dict(t0=T0, dt=DT, min_range=MIN_R, max_range=MAX_R,
                                    ranges=ranges)))
    robot = processes.start(
        [sys.executable, '-m', 'dpso_robot.robot_node', '--ros-args', '-r', '__ns:=/robot_0',
         '-p', 'robot_id:=0', '-p', 'robots:=1', '-p', 'task:=test',
         '-p', 'final_test_repeats:=3',
         '-p', f'eval_seconds:={EVAL_S}', '-p', f'shuffle_seconds:={SHUFFLE_S}',
         '-p', 'shuffle:=random_walk', '-p', f'seed:={SEED}',
         '-p', 'test_weights:=[' + ','.join(f'{w:.6f}' for w in weights) + ']'],
        log_path=str(tmp_path / 'robot.log'))
    rej = tmp_path / 'rejections_adapter.json'
    adapter = processes.start(
        [sys.executable, '-m', 'driver_adapter.adapter_node', '--ros-args', '-r', '__ns:=/robot_0',
         # step_timeout: generous, so that a busy machine's pause between two of a step's nine
         # messages never sends a step out incomplete (it would differ from the plan)
         '-p', 'cmd_timeout:=1.0', '-p', 'step_timeout:=0.5', '-p', f'rejections_file:={rej}',
         '-p', 'left_wheel_joint:=khepera_left_wheel',
         '-p', 'right_wheel_joint:=khepera_right_wheel'], log_path=str(tmp_path / 'adapter.log'))
    out = tmp_path / 'driver.json'
    driver = processes.start_helper('fake_driver.py', plan, out,
                                    log_path=str(tmp_path / 'driver.log'))
    driver.wait(timeout=120)
    got = json.loads(out.read_text())
    assert got['ready'] and got['failed_step'] is None, (got['failed_step'],
                                                         (tmp_path / 'adapter.log').read_text())
    # every step answered with the native command, forwarded to the driver as a Twist
    assert got['answers'] == twists
    # the robot scored both evaluations exactly as the native path does
    assert got['evaluations'] == scores
    # silence: the adapter stopped the motors (a zero Twist), and nothing else came
    assert got['first_stop_after'] is not None
    assert all(t[1:] == [0.0, 0.0] for t in got['after_last'])
    # wheels picked by name, republished under the project's names, with the driver's stamps
    js = got['joint_states']
    assert len(js) >= steps - 2                        # best effort: allow a lost one or two
    for names, vel, stamp in js:
        k = round((stamp * 1e-9 - T0) / DT)
        assert names == ['left_wheel_joint', 'right_wheel_joint']
        assert vel == pytest.approx([-0.1 * k, 1.0 + 0.1 * k])
    # the NaN, the out-of-limits reading and the malformed JointState were counted, not passed on
    processes.kill(adapter, signal.SIGINT)
    adapter.wait(timeout=10)
    assert json.loads(rej.read_text())['rejected'] == {
        'range_nan': 1, 'range_out_of_limits': 1, 'joint_state_lengths': 1}
    assert robot.poll() is None                         # the robot node ran on, unharmed


@pytest.mark.parametrize('param, message', [
    ('ir_topics:=[ds0,ds1]', 'ir_topics must name 9 different topics'),
    ('cmd_timeout:=100.0', 'cmd_timeout: 100.0 is out of range 0.01 .. 60'),
    ('max_hold:=1.5', 'max_hold: expected an integer, got 1.5'),
    ('cmd_vel_topic:=a b', 'bad topic name'),
    ('stamp_tolerance:=0.04', 'two steps would merge'),
])
def test_bad_parameters_stop_the_adapter_with_one_clear_line(processes, param, message):
    p = processes.start([sys.executable, '-m', 'driver_adapter.adapter_node', '--ros-args',
                         '-p', param], stdout=subprocess.PIPE, text=True)
    out, _ = p.communicate(timeout=30)
    assert p.returncode == 2, out
    assert message in out and 'Traceback' not in out, out


def test_an_integer_for_a_float_parameter_is_taken(processes):
    """A YAML `cmd_timeout: 1` means 1.0 s, not a crash."""
    p = processes.start([sys.executable, '-m', 'driver_adapter.adapter_node', '--ros-args',
                         '-p', 'cmd_timeout:=1', '-p', 'step_timeout:=1'],
                        stdout=subprocess.PIPE, text=True)
    text = processes.read_until(p, 'IR from', max_lines=20)
    assert 'cmd_timeout 1 s, step_timeout 1 s' in text and p.poll() is None, text


@pytest.mark.parametrize('sig', [signal.SIGINT, signal.SIGTERM], ids=['SIGINT', 'SIGTERM'])
def test_the_motors_get_a_last_stop_when_the_adapter_is_shut_down(processes, ros_env,
                                                                   monkeypatch, sig):
    import time
    import rclpy
    from geometry_msgs.msg import Twist
    from rclpy.qos import QoSProfile, QoSReliabilityPolicy
    for k in ('ROS_DOMAIN_ID', 'ROS_AUTOMATIC_DISCOVERY_RANGE'):
        monkeypatch.setenv(k, ros_env[k])
    adapter = processes.start([sys.executable, '-m', 'driver_adapter.adapter_node', '--ros-args',
                               '-r', '__ns:=/robot_0', '-p', 'cmd_timeout:=60.0'],
                              stdout=subprocess.PIPE, text=True)
    rclpy.init()
    node = rclpy.create_node('motor_listener')
    got = []
    node.create_subscription(Twist, '/robot_0/driver/cmd_vel', lambda m: got.append(
        (m.linear.x, m.angular.z)), QoSProfile(depth=10, reliability=QoSReliabilityPolicy.RELIABLE))

    def spin_until(cond, timeout):
        end = time.monotonic() + timeout
        while not cond() and time.monotonic() < end:
            rclpy.spin_once(node, timeout_sec=0.05)
        return cond()
    try:
        assert spin_until(lambda: node.count_publishers('/robot_0/driver/cmd_vel') >= 1, 30.0)
        spin_until(lambda: False, 1.0)     # its start-up stop, if it came, has come
        before = len(got)                  # (and with cmd_timeout 60 s no other stop is due)
        processes.kill(adapter, sig)
        assert spin_until(lambda: len(got) > before, 10.0)
        assert got[-1] == (0.0, 0.0)
        out, _ = adapter.communicate(timeout=10)
        assert adapter.returncode == 0 and 'Traceback' not in out, out
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
