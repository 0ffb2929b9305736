"""A lockstep simulator for robot_0 whose /arena_sim/randomize_pose service comes late, as it
can for a robot that has not discovered it yet when its first shuffle starts (30 processes
starting on two cores).

    late_service.py STEPS OUT

Publishes a reading per step (stamped k x 64 ms, the same nine values), waits for the robot's
answer to it and repeats the reading every 0.5 s meanwhile, as arena_sim does. The service is
created only once a step has waited 1.5 s for its answer. OUT (JSON): per step the wall seconds
its answer took; the step during which the service was created; per request, the step it came
in and whether that step had been answered by then."""
import json
import sys
import time

import rclpy
from geometry_msgs.msg import TwistStamped
from rclpy.qos import QoSProfile, QoSReliabilityPolicy

from dpso_common import qos
from dpso_interfaces.msg import IrProximity
from dpso_interfaces.srv import RandomizePose

NS = '/robot_0'
DT_NS = 64_000_000
WAIT_BEFORE_SERVICE = 1.5   # [s]
REPEAT_EVERY = 0.5          # [s], arena_sim's


def main(steps, out_path):
    rclpy.init()
    node = rclpy.create_node('late_service_sim')
    ir_pub = node.create_publisher(IrProximity, f'{NS}/ir_proximity', qos.SENSOR_SUB)
    answered = set()
    node.create_subscription(
        TwistStamped, f'{NS}/cmd_vel', lambda m: answered.add(
            m.header.stamp.sec * 10**9 + m.header.stamp.nanosec),
        QoSProfile(depth=10, reliability=QoSReliabilityPolicy.RELIABLE))
    out = dict(latency=[], service_at=None, requests=[])
    state = dict(step=-1, stamp=None)

    def on_randomize(req, res):
        out['requests'].append(dict(step=state['step'], robot_id=int(req.robot_id),
                                    answered=state['stamp'] in answered))
        res.success, res.message = True, 'applied before the next step'
        return res

    end = time.monotonic() + 60.0
    while not (node.count_subscribers(f'{NS}/ir_proximity') and
               node.count_publishers(f'{NS}/cmd_vel')) and time.monotonic() < end:
        rclpy.spin_once(node, timeout_sec=0.05)
    for k in range(int(steps)):
        stamp = (k + 1) * DT_NS
        state.update(step=k, stamp=stamp)
        m = IrProximity(range_max=0.1, proximity=[0.0] * 9)
        m.header.stamp.sec, m.header.stamp.nanosec = divmod(stamp, 10**9)
        m.header.frame_id = 'robot_0/base_link'
        t0 = sent = time.monotonic()
        ir_pub.publish(m)
        while stamp not in answered and time.monotonic() - t0 < 20.0:
            rclpy.spin_once(node, timeout_sec=0.01)
            now = time.monotonic()
            if out['service_at'] is None and now - t0 > WAIT_BEFORE_SERVICE:
                node.create_service(RandomizePose, '/arena_sim/randomize_pose', on_randomize)
                out['service_at'] = k
            if now - sent > REPEAT_EVERY:
                ir_pub.publish(m)
                sent = now
        out['latency'].append(time.monotonic() - t0 if stamp in answered else None)
        if stamp not in answered:
            break
    json.dump(out, open(out_path, 'w'))
    node.destroy_node()
    rclpy.try_shutdown()


if __name__ == '__main__':
    main(*sys.argv[1:])
