"""dpso_common.cdr reads a TwistStamped's stamp and speeds, and an IrProximity's stamp and
readings, from their bytes exactly as rclpy's deserialize_message does, in either byte order;
anything else is refused, not misread."""
import struct

import numpy as np
import pytest

from dpso_common import cdr

rclpy_serialization = pytest.importorskip('rclpy.serialization', reason='needs rclpy')
from geometry_msgs.msg import TwistStamped  # noqa: E402


def message(rng, frame):
    m = TwistStamped()
    m.header.stamp.sec = int(rng.integers(-2**31, 2**31))
    m.header.stamp.nanosec = int(rng.integers(0, 10**9))
    m.header.frame_id = frame
    m.twist.linear.x, m.twist.linear.y, m.twist.linear.z = (float(v) for v in rng.normal(size=3))
    m.twist.angular.x, m.twist.angular.y, m.twist.angular.z = (float(v) for v in rng.normal(size=3))
    return m


@pytest.mark.parametrize('length', range(0, 20))
def test_reads_what_rclpy_reads_for_every_frame_id_length(length):
    rng = np.random.default_rng(length)
    m = message(rng, 'abcdefghijklmnopqrstuvwxyz'[:length])
    data = rclpy_serialization.serialize_message(m)
    back = rclpy_serialization.deserialize_message(data, TwistStamped)
    assert cdr.read_twist_stamped(data) == (back.header.stamp.sec, back.header.stamp.nanosec,
                                            back.twist.linear.x, back.twist.angular.z)


def test_big_endian_cdr():
    frame = b'robot_3/base_link\x00'
    body = struct.pack('>iII', -5, 123, len(frame)) + frame
    body += bytes(-len(body) % 8) + struct.pack('>6d', 0.25, 0, 0, 0, 0, -1.5)
    assert cdr.read_twist_stamped(b'\x00\x00\x00\x00' + body) == (-5, 123, 0.25, -1.5)


def test_malformed_and_unsupported_bytes_are_refused():
    data = rclpy_serialization.serialize_message(message(np.random.default_rng(1), 'base'))
    for bad in (data[:20], data[:4], b'', data[:4] + b'\x00' * 8 + b'\x00\x00\x00\x00'):
        with pytest.raises(ValueError):
            cdr.read_twist_stamped(bad)
    huge = bytearray(data)
    huge[12:16] = struct.pack('<I', 10**6)          # a frame_id longer than the message
    with pytest.raises(ValueError):
        cdr.read_twist_stamped(bytes(huge))
    with pytest.raises(cdr.Unsupported):
        cdr.read_twist_stamped(b'\x00\x07\x00\x00' + data[4:])     # XCDR2


def ir_message(rng, frame):
    from dpso_interfaces.msg import IrProximity
    m = IrProximity()
    m.header.stamp.sec = int(rng.integers(-2**31, 2**31))
    m.header.stamp.nanosec = int(rng.integers(0, 10**9))
    m.header.frame_id = frame
    m.range_max = float(rng.uniform(0, 1))
    m.proximity = rng.normal(size=9).astype(np.float32)
    return m


@pytest.mark.parametrize('length', range(0, 12))
def test_reads_an_ir_reading_as_rclpy_reads_it(length):
    from dpso_interfaces.msg import IrProximity
    rng = np.random.default_rng(200 + length)
    m = ir_message(rng, 'robot_12/base_link'[:length])
    data = rclpy_serialization.serialize_message(m)
    back = rclpy_serialization.deserialize_message(data, IrProximity)
    sec, nanosec, prox = cdr.read_ir_proximity(data)
    assert (sec, nanosec) == (back.header.stamp.sec, back.header.stamp.nanosec)
    assert np.array(prox, dtype=float).tobytes() == np.array(back.proximity, dtype=float).tobytes()
    with pytest.raises(ValueError):
        cdr.read_ir_proximity(data[:-1])
    with pytest.raises(cdr.Unsupported):
        cdr.read_ir_proximity(b'\x00\x07\x00\x00' + data[4:])
