"""The driver adapter: a driver speaking the common ROS conventions drives the unchanged robot node.

Runs in the robot's namespace (robot_<i>), beside the robot node (docs/DRIVER.md):
  driver/ds0..ds8 (sensor_msgs/Range [m])   -> ir_proximity (dpso_interfaces/IrProximity [0, 1])
  cmd_vel (geometry_msgs/TwistStamped)      -> driver/cmd_vel (geometry_msgs/Twist), and a zero
                                               Twist when commands stop for cmd_timeout s
  driver/joint_states (any joint names)     -> joint_states (left_wheel_joint, right_wheel_joint)
Thin glue: the conversions are convert.py, collector.py and watchdog.py. Bad input is counted
per reason (RejectionLog, /diagnostics) and dropped.
"""
from geometry_msgs.msg import Twist, TwistStamped
from rclpy.clock import Clock, ClockType
from rclpy.duration import Duration
from rclpy.exceptions import NameValidationException
from rclpy.node import Node
from rclpy.qos import QoSProfile, QoSReliabilityPolicy, qos_profile_sensor_data
from sensor_msgs.msg import JointState, Range

from dpso_interfaces.msg import IrProximity

from dpso_common import diagnostics, khepera, qos
from dpso_common.background import BackgroundWriter
from dpso_common.config import ConfigError
from dpso_common.params import declare
from dpso_common.rejections import RejectionLog
from dpso_common.spin import run_node

from .collector import StepCollector
from .convert import WHEEL_JOINTS, check_twist, pick_wheels, range_to_proximity
from .spec import SPEC, check
from .watchdog import CommandWatchdog

STOP_ACK_WAIT = 1.0   # [s] of wall time the last zero Twist may take to be acknowledged
RELIABLE_10 = QoSProfile(depth=10, reliability=QoSReliabilityPolicy.RELIABLE)


class DriverAdapter(Node):
    def __init__(self):
        super().__init__('driver_adapter')
        p = declare(self, SPEC)
        try:
            check(p)
        except ConfigError as e:
            self.get_logger().fatal(f'bad parameter: {e}')
            raise SystemExit(2)
        ir_topics, cmd_topic = p['ir_topics'], p['cmd_vel_topic']
        js_topic = p['joint_states_topic']
        left, right, frame = p['left_wheel_joint'], p['right_wheel_joint'], p['frame_id']
        cmd_timeout, step_timeout = p['cmd_timeout'], p['step_timeout']
        tolerance, max_hold, control_dt = p['stamp_tolerance'], p['max_hold'], p['control_dt']
        rej_file = p['rejections_file']
        self.left, self.right = left, right
        ns = self.get_namespace().strip('/')
        self.frame = frame or f'{ns or "robot"}/base_link'
        self.writer = BackgroundWriter()        # file writes off the control path
        self.rejections = RejectionLog(rej_file or None, writer=self.writer,
                                       node=f'driver_adapter {ns}')
        if self.rejections.load_error:
            self.get_logger().error(f'rejection counts restart: {self.rejections.load_error}')
        self.collector = StepCollector(khepera.NUM_SENSORS, step_timeout, tolerance, max_hold,
                                       control_dt)
        self.watchdog = CommandWatchdog(cmd_timeout)
        self.counts = dict(steps_complete=0, steps_held=0, steps_dropped=0, commands=0)
        self.wall = Clock(clock_type=ClockType.STEADY_TIME)

        self.ir_pub = self.create_publisher(IrProximity, 'ir_proximity', qos_profile_sensor_data)
        self.js_pub = self.create_publisher(JointState, 'joint_states', qos_profile_sensor_data)
        self.create_subscription(TwistStamped, 'cmd_vel', self.on_cmd, RELIABLE_10)
        try:                                    # the driver's names, from parameters
            self.twist_pub = self.create_publisher(Twist, cmd_topic, RELIABLE_10)
            for i, topic in enumerate(ir_topics):
                self.create_subscription(Range, topic, lambda m, i=i: self.on_range(i, m),
                                         qos.SENSOR_SUB)
            self.create_subscription(JointState, js_topic, self.on_joints, qos.SENSOR_SUB)
        except NameValidationException as e:
            self.get_logger().fatal(f'bad topic name in the parameters: {e}'.replace('\n', ' '))
            raise SystemExit(2)
        self.create_timer(step_timeout / 2, self.on_step_timer, clock=self.wall)
        self.create_timer(min(cmd_timeout / 5, 0.1), self.on_watchdog, clock=self.wall)
        self.create_timer(1.0, self.rejections.maybe_write, clock=self.wall)
        diagnostics.publish_periodically(self, lambda: [diagnostics.status(
            f'driver_adapter: {ns}', ns, self.rejections.counts, self.rejections.write_errors,
            dict(self.counts, stops=self.watchdog.stops))])
        self.get_logger().info(f'IR from {ir_topics[0]}..{ir_topics[-1]}, Twist to {cmd_topic}, '
                               f'wheels {left!r} / {right!r} of {js_topic}; cmd_timeout '
                               f'{cmd_timeout:g} s, step_timeout {step_timeout:g} s')

    def _now(self):
        return self.wall.now().nanoseconds * 1e-9

    def _reject(self, reason):
        self.rejections.count(reason)
        self.get_logger().warn(f'rejected input ({reason}); counts so far: '
                               f'{self.rejections.counts}', throttle_duration_sec=5.0)

    # --- IR -----------------------------------------------------------------------
    def on_range(self, index, msg):
        stamp = msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec
        if stamp == 0:
            return self._reject('range_no_stamp')
        value, bad = range_to_proximity(msg.range, msg.min_range, msg.max_range)
        if bad:
            return self._reject(bad)
        steps, bad = self.collector.add(index, stamp, value, msg.max_range, self._now())
        if bad:
            self._reject(bad)
        self._publish(steps)

    def on_step_timer(self):
        self._publish(self.collector.expire(self._now()))

    def _publish(self, steps):
        for s in steps:
            if s.proximity is None:
                self.counts['steps_dropped'] += 1
                self.get_logger().warn(f'IR step dropped: sensors {list(s.held)} missing for '
                                       'too long', throttle_duration_sec=5.0)
                continue
            self.counts['steps_held' if s.held else 'steps_complete'] += 1
            m = IrProximity()
            m.header.stamp.sec, m.header.stamp.nanosec = divmod(s.stamp, 1_000_000_000)
            m.header.frame_id = self.frame
            m.range_max = float(s.range_max)
            m.proximity = [float(v) for v in s.proximity]
            self.ir_pub.publish(m)

    # --- commands -------------------------------------------------------------------
    def on_cmd(self, msg):
        t = msg.twist
        bad = check_twist((t.linear.x, t.linear.y, t.linear.z),
                          (t.angular.x, t.angular.y, t.angular.z))
        if bad:
            return self._reject(bad)
        self.watchdog.command(self._now())
        self.counts['commands'] += 1
        self.twist_pub.publish(t)

    def on_watchdog(self):
        if self.watchdog.stop_due(self._now()):
            self.twist_pub.publish(Twist())

    def stop_motors(self):
        """One last zero Twist (on shutdown), if the middleware still takes it, and a wait
        (STOP_ACK_WAIT at most) until the driver has it: the process ends right after."""
        try:
            self.twist_pub.publish(Twist())
            self.twist_pub.wait_for_all_acked(Duration(seconds=STOP_ACK_WAIT))
        except Exception:  # noqa: BLE001 - the context may be gone already
            pass

    def close(self):
        # on Ctrl-C / SIGTERM too: run_node calls it while the context still takes the Twist
        self.stop_motors()
        self.rejections.close()
        self.writer.close()

    # --- wheels ---------------------------------------------------------------------
    def on_joints(self, msg):
        got, bad = pick_wheels(msg.name, msg.position, msg.velocity, msg.effort,
                               self.left, self.right)
        if bad:
            return self._reject(bad)
        out = JointState(name=list(WHEEL_JOINTS), position=got[0], velocity=got[1],
                         effort=got[2])
        out.header = msg.header
        self.js_pub.publish(out)


def main(args=None):
    run_node(DriverAdapter, args, on_exit=lambda n: n.close())


if __name__ == '__main__':
    main()
