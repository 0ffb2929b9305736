"""A fake standard robot driver in /robot_0/driver: one sensor_msgs/Range topic per IR sensor
(metres), wheels as sensor_msgs/JointState with names of its own, commands as geometry_msgs/Twist.

    fake_driver.py PLAN OUT

PLAN (JSON): {"t0": s, "dt": s, "min_range": m, "max_range": m, "ranges": [[9 per step]]}, a
range null = not sent, "nan" / "inf" / "-inf" as strings. Lockstep: publishes a step, waits for
the robot's stamped answer to it (robot_0/cmd_vel) and for the Twist the adapter forwards, then
the next step. After the last step it listens for the watchdog's zero Twist. OUT (JSON): the
answers, evaluation records, republished joint states, what came after the last step. At step 3
it also sends a malformed JointState (two names, three velocities)."""
import json
import sys
import time

import rclpy
from geometry_msgs.msg import Twist, TwistStamped
from rclpy.qos import QoSProfile, QoSReliabilityPolicy, qos_profile_sensor_data
from sensor_msgs.msg import JointState, Range

from dpso_common import qos
from dpso_interfaces.msg import EvaluationRecord

NS = '/robot_0'
RELIABLE = QoSProfile(depth=100, reliability=QoSReliabilityPolicy.RELIABLE)
JOINTS = ['caster_joint', 'khepera_right_wheel', 'khepera_left_wheel']


def main(plan_path, out_path):
    plan = json.load(open(plan_path))
    rclpy.init()
    node = rclpy.create_node('fake_driver')
    range_pubs = [node.create_publisher(Range, f'{NS}/driver/ds{i}', qos_profile_sensor_data)
                  for i in range(9)]
    js_pub = node.create_publisher(JointState, f'{NS}/driver/joint_states',
                                   qos_profile_sensor_data)
    twists, answers, evals, joints = [], {}, [], []
    node.create_subscription(Twist, f'{NS}/driver/cmd_vel',
                             lambda m: twists.append((time.monotonic(), m.linear.x, m.angular.z)),
                             RELIABLE)
    node.create_subscription(
        TwistStamped, f'{NS}/cmd_vel', lambda m: answers.setdefault(
            m.header.stamp.sec * 10**9 + m.header.stamp.nanosec, (m.twist.linear.x,
                                                                 m.twist.angular.z)), RELIABLE)
    node.create_subscription(EvaluationRecord, '/swarm/evaluations',
                             lambda m: evals.append(m.performance), qos.EVALUATIONS_SUB)
    node.create_subscription(JointState, f'{NS}/joint_states', lambda m: joints.append(
        [list(m.name), list(m.velocity), m.header.stamp.sec * 10**9 + m.header.stamp.nanosec]),
        qos.SENSOR_SUB)

    def spin_until(cond, timeout):
        end = time.monotonic() + timeout
        while not cond() and time.monotonic() < end:
            rclpy.spin_once(node, timeout_sec=0.01)
        return cond()

    def ready():
        c = node.count_subscribers
        return (all(c(f'{NS}/driver/ds{i}') >= 1 for i in range(9))
                and c(f'{NS}/ir_proximity') >= 1 and node.count_publishers(f'{NS}/ir_proximity')
                and c(f'{NS}/cmd_vel') >= 2 and node.count_publishers(f'{NS}/driver/cmd_vel')
                and c(f'{NS}/driver/joint_states') >= 1
                and node.count_publishers(f'{NS}/joint_states'))
    out = dict(ready=spin_until(ready, 60.0), answers=[], failed_step=None)
    spin_until(lambda: False, 1.0)          # let every endpoint match
    dt_ns = int(round(plan['dt'] * 1e9))
    for k, row in enumerate(plan['ranges'] if out['ready'] else []):
        stamp = int(round(plan['t0'] * 1e9)) + k * dt_ns
        sec, nsec = divmod(stamp, 10**9)
        for i, r in enumerate(row):
            if r is None:
                continue
            m = Range(radiation_type=Range.INFRARED, field_of_view=0.5,
                      min_range=plan['min_range'], max_range=plan['max_range'], range=float(r))
            m.header.stamp.sec, m.header.stamp.nanosec = sec, nsec
            m.header.frame_id = f'robot_0/ds{i}'
            range_pubs[i].publish(m)
        js = JointState(name=JOINTS, velocity=[9.0, 1.0 + 0.1 * k, -0.1 * k])
        js.header.stamp.sec, js.header.stamp.nanosec = sec, nsec
        js_pub.publish(js)
        if k == 3:          # a broken one: two names, three velocities
            js_pub.publish(JointState(name=JOINTS[1:], velocity=[1.0, 2.0, 3.0]))
        seen = len(twists)
        if not spin_until(lambda: stamp in answers and any(
                (t[1], t[2]) == answers[stamp] for t in twists[seen:]), 10.0):
            out['failed_step'] = k
            break
        out['answers'].append(answers[stamp])
    last = time.monotonic()
    spin_until(lambda: any(t[0] > last and (t[1], t[2]) == (0.0, 0.0) for t in twists), 10.0)
    stops = [t[0] - last for t in twists if t[0] > last and (t[1], t[2]) == (0.0, 0.0)]
    out.update(evaluations=evals, joint_states=joints,
               after_last=[[t[0] - last, t[1], t[2]] for t in twists if t[0] > last],
               first_stop_after=stops[0] if stops else None)
    json.dump(out, open(out_path, 'w'))
    node.destroy_node()
    rclpy.try_shutdown()


if __name__ == '__main__':
    main(*sys.argv[1:])
