"""A lockstep driver for robot_0 that records its learning status.

    status_driver.py STEPS OUT

Publishes a reading per step (stamped k x 64 ms, k = 1..STEPS, nothing in sight), waits for the
robot's answer to it (repeating the reading every 0.5 s meanwhile, as arena_sim does), then the
next. OUT (JSON): [[stamp ns, phase]] of every learning_status received."""
import json
import sys
import time

import rclpy
from geometry_msgs.msg import TwistStamped
from rclpy.qos import QoSProfile, QoSReliabilityPolicy

from dpso_common import qos
from dpso_interfaces.msg import IrProximity, LearningStatus

NS = '/robot_0'
DT_NS = 64_000_000


def stamp_ns(h):
    return h.stamp.sec * 10**9 + h.stamp.nanosec


def main(steps, out_path):
    rclpy.init()
    node = rclpy.create_node('status_driver')
    ir_pub = node.create_publisher(IrProximity, f'{NS}/ir_proximity', qos.SENSOR_SUB)
    answered, statuses = set(), []
    node.create_subscription(TwistStamped, f'{NS}/cmd_vel',
                             lambda m: answered.add(stamp_ns(m.header)),
                             QoSProfile(depth=10, reliability=QoSReliabilityPolicy.RELIABLE))
    node.create_subscription(LearningStatus, f'{NS}/learning_status',
                             lambda m: statuses.append([stamp_ns(m.header), int(m.phase)]),
                             qos.STATUS_SUB)
    end = time.monotonic() + 60.0
    while not (node.count_subscribers(f'{NS}/ir_proximity') and
               node.count_publishers(f'{NS}/learning_status')) and time.monotonic() < end:
        rclpy.spin_once(node, timeout_sec=0.05)
    for k in range(1, int(steps) + 1):
        m = IrProximity(range_max=0.1, proximity=[0.0] * 9)
        m.header.stamp.sec, m.header.stamp.nanosec = divmod(k * DT_NS, 10**9)
        m.header.frame_id = 'robot_0/base_link'
        t0 = sent = time.monotonic()
        ir_pub.publish(m)
        while k * DT_NS not in answered and time.monotonic() - t0 < 20.0:
            rclpy.spin_once(node, timeout_sec=0.01)
            if time.monotonic() - sent > 0.5:
                ir_pub.publish(m)
                sent = time.monotonic()
    end = time.monotonic() + 1.0            # the last statuses on their way
    while time.monotonic() < end:
        rclpy.spin_once(node, timeout_sec=0.05)
    json.dump(statuses, open(out_path, 'w'))
    node.destroy_node()
    rclpy.try_shutdown()


if __name__ == '__main__':
    main(*sys.argv[1:])
