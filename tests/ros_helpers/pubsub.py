"""Publishes (mode 'pub') or receives (mode 'sub') one of every dpso_interfaces message on
/dpso_test/<Name>. The receiver prints one JSON line per message type, then exits."""
import json
import sys
import time

import rclpy
from rclpy.qos import QoSDurabilityPolicy, QoSProfile, QoSReliabilityPolicy

from messages import SAMPLES, make, to_plain  # noqa: E402  (run with tests/ros_helpers on path)
from dpso_interfaces import msg

QOS = QoSProfile(depth=1, reliability=QoSReliabilityPolicy.RELIABLE,
                 durability=QoSDurabilityPolicy.TRANSIENT_LOCAL)


def main(mode, timeout=20.0):
    rclpy.init()
    node = rclpy.create_node('dpso_test_' + mode)
    got = {}
    if mode == 'pub':
        pubs = {n: node.create_publisher(getattr(msg, n), '/dpso_test/' + n, QOS) for n in SAMPLES}
        for n, p in pubs.items():
            p.publish(make(n))
        end = time.time() + timeout  # stay alive so transient-local samples reach late joiners
        while time.time() < end:
            rclpy.spin_once(node, timeout_sec=0.1)
    else:
        for n in SAMPLES:
            node.create_subscription(getattr(msg, n), '/dpso_test/' + n,
                                     lambda m, n=n: got.setdefault(n, to_plain(m)), QOS)
        end = time.time() + timeout
        while time.time() < end and len(got) < len(SAMPLES):
            rclpy.spin_once(node, timeout_sec=0.1)
        for n, v in got.items():
            print('MSG ' + json.dumps({n: v}), flush=True)  # DDS may log to stdout too
    node.destroy_node()
    rclpy.try_shutdown()


if __name__ == '__main__':
    main(sys.argv[1])
