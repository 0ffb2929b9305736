"""The two messages of every control step read straight from their CDR bytes (plain CDR).

rclpy builds a Python message of several nested objects for every message it hears or sends
(34 us for a TwistStamped, 19 us for an IrProximity here on a 2-core VM). The simulator hears a
TwistStamped per robot per control step and needs four numbers of it; a robot hears one
IrProximity. So both read the bytes with struct (under 1 us); what they send is patched into
a template (cdr_patch). Bytes in an encapsulation other than plain CDR
raise Unsupported (the caller deserialises them with rclpy); bytes too short or inconsistent
raise ValueError. tests/test_cdr.py checks every number against rclpy's deserialisation for
random frame ids and values.
"""
import struct

_ENDIAN = {b'\x00\x01': '<', b'\x00\x00': '>'}     # CDR_LE, CDR_BE (encapsulation id)
_HEAD = {e: struct.Struct(e + 'iII') for e in '<>'}  # stamp sec, nanosec; frame_id length
_TWIST = {e: struct.Struct(e + '6d') for e in '<>'}   # linear x y z, angular x y z
_IR = {e: struct.Struct(e + '10f') for e in '<>'}     # range_max, proximity[9]


class Unsupported(ValueError):
    """An encapsulation this reader does not parse (e.g. XCDR2)."""


def _header(data, what):
    """(byte order, sec, nanosec, offset just past frame_id) of a message opening with a
    std_msgs/Header."""
    e = _ENDIAN.get(bytes(data[:2]))
    if e is None:
        raise Unsupported(f'encapsulation {bytes(data[:2]).hex()} is not plain CDR')
    if len(data) < 16:
        raise ValueError(f'too short for {what}')
    sec, nanosec, n = _HEAD[e].unpack_from(data, 4)
    if n < 1:                       # a CDR string counts its terminating NUL
        raise ValueError('bad frame_id length')
    return e, sec, nanosec, 12 + n


def read_twist_stamped(data):
    """(sec, nanosec, linear.x [m/s], angular.z [rad/s]) of a serialised TwistStamped."""
    e, sec, nanosec, end = _header(data, 'a TwistStamped')
    at = (end + 7) & ~7             # float64s align to 8 from the end of the encapsulation
    if len(data) < 4 + at + 48:
        raise ValueError('too short for a TwistStamped')
    v = _TWIST[e].unpack_from(data, 4 + at)
    return sec, nanosec, v[0], v[5]


def read_ir_proximity(data):
    """(sec, nanosec, proximity: 9 floats [0..1]) of a serialised dpso_interfaces/IrProximity
    (float32 values, exactly as rclpy's array holds them)."""
    e, sec, nanosec, end = _header(data, 'an IrProximity')
    at = (end + 3) & ~3
    if len(data) < 4 + at + 40:
        raise ValueError('too short for an IrProximity')
    return sec, nanosec, _IR[e].unpack_from(data, 4 + at)[1:]
