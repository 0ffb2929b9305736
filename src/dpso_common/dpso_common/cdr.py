"""Reading geometry_msgs/TwistStamped straight from its CDR bytes (plain CDR, either byte order).

rclpy builds a Python message of five nested objects for every TwistStamped it hears (34 us here
on a 2-core VM); the simulator hears one per robot per control step and needs four numbers of
it, so it takes the bytes and reads them with struct (under 1 us). Bytes in an encapsulation
other than plain CDR raise Unsupported (the caller deserialises them with rclpy); bytes too short
or inconsistent for a TwistStamped raise ValueError. tests/test_cdr.py checks the numbers against
rclpy's deserialize_message for random frame ids and values.
"""
import struct

_ENDIAN = {b'\x00\x01': '<', b'\x00\x00': '>'}     # CDR_LE, CDR_BE (encapsulation id)
_HEAD = {e: struct.Struct(e + 'iII') for e in '<>'}  # stamp sec, nanosec; frame_id length
_TWIST = {e: struct.Struct(e + '6d') for e in '<>'}   # linear x y z, angular x y z


class Unsupported(ValueError):
    """An encapsulation this reader does not parse (e.g. XCDR2)."""


def read_twist_stamped(data):
    """(sec, nanosec, linear.x [m/s], angular.z [rad/s]) of a serialised TwistStamped."""
    e = _ENDIAN.get(bytes(data[:2]))
    if e is None:
        raise Unsupported(f'encapsulation {bytes(data[:2]).hex()} is not plain CDR')
    if len(data) < 16:
        raise ValueError('too short for a TwistStamped')
    sec, nanosec, n = _HEAD[e].unpack_from(data, 4)
    if n < 1:                       # a CDR string counts its terminating NUL
        raise ValueError('bad frame_id length')
    at = (12 + n + 7) & ~7          # float64s align to 8 from the end of the encapsulation
    if len(data) < 4 + at + 48:
        raise ValueError('too short for a TwistStamped')
    v = _TWIST[e].unpack_from(data, 4 + at)
    return sec, nanosec, v[0], v[5]
