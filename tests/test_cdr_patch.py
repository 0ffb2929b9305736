"""The simulator (its readings, its tap) and the robots (their commands) patch each step's stamp
and numbers into CDR templates (dpso_common.cdr_patch): the bytes must decode to exactly the
message serialised the normal way, and be as long. (Not byte-equal: the middleware leaves the
alignment padding after a string unset, so even two serialisations of one message can differ
there.)"""
import array
import struct

import numpy as np
import pytest
from rclpy.serialization import deserialize_message, serialize_message

from dpso_common.cdr_patch import Patcher
from dpso_interfaces.msg import IrProximity
from geometry_msgs.msg import TwistStamped
from sensor_msgs.msg import JointState


@pytest.mark.parametrize('robot', [0, 7, 42])
def test_patched_bytes_equal_serialised_messages(robot):
    rng = np.random.default_rng(robot)
    ir = IrProximity()
    ir.header.frame_id = f'robot_{robot}/base_link'      # frame ids of several lengths
    ir.range_max = 0.1
    js = JointState()
    js.header.frame_id = ir.header.frame_id
    js.name = ['left_wheel_joint', 'right_wheel_joint']
    js.velocity = [0.0, 0.0]
    pi, pj = Patcher(ir, [('proximity', 'f')]), Patcher(js, [('velocity', 'd')])
    for _ in range(200):
        sec, nsec = int(rng.integers(0, 2**31 - 1)), int(rng.integers(0, 10**9))
        prox = rng.uniform(0, 1, 9).astype(np.float32)
        vel = rng.normal(0, 10, 2)
        ir.header.stamp.sec, ir.header.stamp.nanosec = sec, nsec
        ir.proximity = array.array('f', prox.tobytes())
        js.header.stamp.sec, js.header.stamp.nanosec = sec, nsec
        js.velocity = array.array('d', vel.tobytes())
        for patched, msg in ((pi.patch(sec, nsec, prox.tobytes()), ir),
                             (pj.patch(sec, nsec, vel.tobytes()), js)):
            assert len(patched) == len(serialize_message(msg))
            got = deserialize_message(patched, type(msg))
            assert (got.header.stamp.sec, got.header.stamp.nanosec, got.header.frame_id) == \
                (sec, nsec, msg.header.frame_id)
            if isinstance(msg, IrProximity):
                assert np.array_equal(got.proximity, prox) and got.range_max == np.float32(0.1)
            else:
                assert np.array_equal(got.velocity, vel) and list(got.name) == list(msg.name)


def test_a_wrong_length_is_refused():
    js = JointState()
    js.name, js.velocity = ['a', 'b'], [0.0, 0.0]
    with pytest.raises(ValueError):
        Patcher(js, [('velocity', 'd')]).patch(0, 0, b'\0' * 8)


@pytest.mark.parametrize('length', range(0, 20))
def test_a_command_patched_into_its_template_is_the_command(length):
    """Scalar fields by their path (a robot's cmd_vel): every frame_id length, so every
    alignment of the float64s after the string."""
    rng = np.random.default_rng(100 + length)
    m = TwistStamped()
    m.header.frame_id = 'abcdefghijklmnopqrstuvwxyz'[:length]
    p = Patcher(m, [('twist.linear.x', 'd'), ('twist.angular.z', 'd')])
    for _ in range(20):
        m.header.stamp.sec = int(rng.integers(-2**31, 2**31))
        m.header.stamp.nanosec = int(rng.integers(0, 10**9))
        m.twist.linear.x, m.twist.angular.z = (float(v) for v in rng.normal(size=2))
        data = p.patch(m.header.stamp.sec, m.header.stamp.nanosec,
                       struct.pack('<d', m.twist.linear.x), struct.pack('<d', m.twist.angular.z))
        assert len(data) == len(serialize_message(m))
        assert deserialize_message(data, TwistStamped) == m
