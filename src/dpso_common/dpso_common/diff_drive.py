"""Differential-drive conversions shared by the robot node and any driver or simulator.

Wheel speeds are linear speeds of the wheel rims [m/s]; a body twist is (v [m/s], omega [rad/s]);
encoder joint velocities are wheel angular velocities [rad/s]. The round trips here are the
only place these conversions happen, so every path (ROS or headless) sees the same numbers.
"""
from .khepera import AXLE_LENGTH, WHEEL_RADIUS


def wheels_to_twist(v_left, v_right, axle=AXLE_LENGTH):
    """Wheel rim speeds [m/s] -> (linear [m/s], angular [rad/s]) of the body."""
    return 0.5 * (v_left + v_right), (v_right - v_left) / axle


def twist_to_wheels(linear, angular, axle=AXLE_LENGTH):
    """(linear [m/s], angular [rad/s]) -> wheel rim speeds (left, right) [m/s]."""
    half = 0.5 * angular * axle
    return linear - half, linear + half


def wheel_to_joint_velocity(v, radius=WHEEL_RADIUS):
    """Wheel rim speed [m/s] -> joint angular velocity [rad/s] (what encoders report)."""
    return v / radius


def joint_to_wheel_velocity(omega, radius=WHEEL_RADIUS):
    """Joint angular velocity [rad/s] -> wheel rim speed [m/s]."""
    return omega * radius


def command_round_trip(v_left, v_right, axle=AXLE_LENGTH):
    """The wheel speeds a driver recovers from the twist this robot sends (float64 both ways)."""
    return twist_to_wheels(*wheels_to_twist(v_left, v_right, axle), axle)


def encoder_round_trip(v, radius=WHEEL_RADIUS):
    """The wheel speed a robot recovers from the joint velocity a driver reports."""
    return joint_to_wheel_velocity(wheel_to_joint_velocity(v, radius), radius)
