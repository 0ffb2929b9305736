"""Minimal stand-in for a robot node, for lockstep tests and the ROS bench.

Answers every ``robot_<id>/ir_proximity`` message with a ``robot_<id>/cmd_vel`` TwistStamped
carrying the same stamp and a constant body twist (``linear`` [m/s], ``angular`` [rad/s]).
It handles bytes as the robot node does (dpso_common.cdr reads the stamp, cdr_patch writes it into
the command's template) and nothing else, so the ROS bench measures the transport's ceiling.

    python -m arena_sim.echo_robot --ros-args -p robot_id:=3
"""
from __future__ import annotations

from rclpy.node import Node
from rclpy.qos import QoSProfile, QoSReliabilityPolicy, qos_profile_sensor_data
from rclpy.serialization import deserialize_message
from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor

from geometry_msgs.msg import TwistStamped

from dpso_interfaces.msg import IrProximity

from dpso_common import cdr
from dpso_common.cdr_patch import Patcher
from dpso_common.khepera import MAX_WHEEL_SPEED
from dpso_common.spin import run_node


class EchoRobot(Node):

    def __init__(self):
        super().__init__('echo_robot')
        self.robot_id = self.declare_parameter('robot_id', 0, ParameterDescriptor(
            description='robot index: topics robot_<id>/ir_proximity and robot_<id>/cmd_vel',
            integer_range=[IntegerRange(from_value=0, to_value=65535, step=1)])).value
        lin = self.declare_parameter('linear', MAX_WHEEL_SPEED, ParameterDescriptor(
            description='forward speed commanded [m/s]',
            floating_point_range=[FloatingPointRange(from_value=-1.0, to_value=1.0)])).value
        ang = self.declare_parameter('angular', 0.0, ParameterDescriptor(
            description='turn rate commanded [rad/s]',
            floating_point_range=[FloatingPointRange(from_value=-20.0, to_value=20.0)])).value
        out = TwistStamped()
        out.header.frame_id = f'robot_{self.robot_id}/base_link'
        out.twist.linear.x = float(lin)
        out.twist.angular.z = float(ang)
        self.out = Patcher(out)
        self.pub = self.create_publisher(
            TwistStamped, f'robot_{self.robot_id}/cmd_vel',
            QoSProfile(depth=10, reliability=QoSReliabilityPolicy.RELIABLE))
        self.create_subscription(IrProximity, f'robot_{self.robot_id}/ir_proximity',
                                 self.on_ir, qos_profile_sensor_data, raw=True)

    def on_ir(self, data):
        try:
            sec, nanosec, _ = cdr.read_ir_proximity(data)
        except cdr.Unsupported:     # another encapsulation: rclpy reads it
            stamp = deserialize_message(data, IrProximity).header.stamp
            sec, nanosec = stamp.sec, stamp.nanosec
        except ValueError:          # bytes that are no IrProximity: no answer
            return
        self.pub.publish(self.out.patch(sec, nanosec))


def main(args=None):
    run_node(EchoRobot, args)


if __name__ == '__main__':
    main()
