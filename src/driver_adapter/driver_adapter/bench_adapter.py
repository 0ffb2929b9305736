"""Latency the adapter adds to one control step: scripts/bench adapter [--steps N].

Two robot nodes in 'test' mode on a private ROS_DOMAIN_ID: robot_0 fed IrProximity directly
(answer: its TwistStamped), robot_1 fed nine Range topics through driver_adapter (answer: the
Twist the adapter forwards). This process plays the driver, one step at a time, and times each
round trip [ms]. Prints the medians; last line `adapter_added_latency_ms: X ms` (median through
the adapter minus median direct).
"""
import argparse
import os
import signal
import subprocess
import sys
import time

import numpy as np


def _env(domain):
    return dict(os.environ, ROS_DOMAIN_ID=str(domain), ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST',
                PYTHONUNBUFFERED='1')


def _start(args, env):
    return subprocess.Popen([sys.executable, '-m', *args], env=env, stdout=subprocess.DEVNULL,
                            stderr=subprocess.DEVNULL, start_new_session=True)


def _stop(procs):
    for p in procs:
        os.killpg(p.pid, signal.SIGINT)
    for p in procs:
        try:
            p.wait(timeout=5)
        except subprocess.TimeoutExpired:
            os.killpg(p.pid, signal.SIGKILL)
            p.wait()


def run(steps=300, domain=None):
    domain = domain or 1 + (os.getpid() * 17 + 31) % 100
    env = _env(domain)
    robot = ['dpso_robot.robot_node', '--ros-args', '-p', 'robots:=2', '-p', 'task:=test',
             '-p', 'final_test_repeats:=100000', '-p', 'shuffle:=random_walk']
    procs = [_start(robot + ['-r', '__ns:=/robot_0', '-p', 'robot_id:=0'], env),
             _start(robot + ['-r', '__ns:=/robot_1', '-p', 'robot_id:=1'], env),
             _start(['driver_adapter.adapter_node', '--ros-args', '-r', '__ns:=/robot_1'], env)]
    os.environ.update(env)
    import rclpy
    from geometry_msgs.msg import Twist, TwistStamped
    from rclpy.qos import QoSProfile, QoSReliabilityPolicy, qos_profile_sensor_data
    from sensor_msgs.msg import Range
    from dpso_interfaces.msg import IrProximity
    rclpy.init()
    node = rclpy.create_node('bench_adapter_driver')
    reliable = QoSProfile(depth=10, reliability=QoSReliabilityPolicy.RELIABLE)
    ir_pub = node.create_publisher(IrProximity, '/robot_0/ir_proximity', qos_profile_sensor_data)
    range_pubs = [node.create_publisher(Range, f'/robot_1/driver/ds{i}', qos_profile_sensor_data)
                  for i in range(9)]
    got = []
    node.create_subscription(TwistStamped, '/robot_0/cmd_vel', lambda m: got.append(0), reliable)
    node.create_subscription(Twist, '/robot_1/driver/cmd_vel', lambda m: got.append(1), reliable)

    def spin_until(cond, timeout):
        end = time.monotonic() + timeout
        while not cond() and time.monotonic() < end:
            rclpy.spin_once(node, timeout_sec=0.001)
        return cond()
    try:
        ready = spin_until(lambda: node.count_subscribers('/robot_0/ir_proximity') >= 1 and all(
            node.count_subscribers(f'/robot_1/driver/ds{i}') >= 1 for i in range(9)) and
            node.count_subscribers('/robot_1/ir_proximity') >= 1, 60.0)
        if not ready:
            raise SystemExit('the robot nodes and the adapter did not come up within 60 s')
        spin_until(lambda: False, 2.0)
        got.clear()                        # the adapter's watchdog zeros before any command
        rng = np.random.default_rng(0)
        times = {0: [], 1: []}
        for k in range(steps):
            stamp = 1000 * 10**9 + k * 64_000_000
            sec, nsec = divmod(stamp, 10**9)
            prox = rng.uniform(0.0, 1.0, 9)
            for who in (0, 1):
                got.clear()
                t = time.perf_counter()
                if who == 0:
                    m = IrProximity(range_max=0.1, proximity=prox.tolist())
                    m.header.stamp.sec, m.header.stamp.nanosec = sec, nsec
                    ir_pub.publish(m)
                else:
                    for i, p in enumerate(prox):
                        r = Range(min_range=0.0, max_range=0.1, range=float(0.1 * (1 - p)))
                        r.header.stamp.sec, r.header.stamp.nanosec = sec, nsec
                        range_pubs[i].publish(r)
                if spin_until(lambda: who in got, 2.0):
                    times[who].append((time.perf_counter() - t) * 1e3)
        direct, adapted = (float(np.median(times[w])) for w in (0, 1))
        print(f'steps answered: direct {len(times[0])}/{steps}, through the adapter '
              f'{len(times[1])}/{steps}')
        print(f'direct_round_trip_ms: {direct:.2f} ms')
        print(f'adapter_round_trip_ms: {adapted:.2f} ms')
        print(f'adapter_added_latency_ms: {adapted - direct:.2f} ms')
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
        _stop(procs)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--steps', type=int, default=300)
    run(ap.parse_args(argv).steps)


if __name__ == '__main__':
    main()
