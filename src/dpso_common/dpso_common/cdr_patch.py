"""CDR bytes of a message whose layout is fixed (frame id, joint names, array lengths), with its
stamp and numeric fields (arrays, or scalars such as `twist.linear.x`) written into a template
instead of serialising the whole message again: the simulator's readings and tap, and each
robot's command, cost a bytes copy every step, not a message and its serialisation (7 to 24 us
each on a 2-core VM). The offsets are found by
serialising probe values once; tests/test_cdr_patch.py checks the bytes against rclpy's
serialize_message for random values.
"""
import copy
import struct

from rclpy.serialization import serialize_message

_STAMP = struct.Struct('<iI')
_PROBE_STAMP = (0x5A5A1234, 0x3C3C5678)


def _find_once(data, pattern, what):
    at = data.find(pattern)
    if at < 0 or data.find(pattern, at + 1) >= 0:
        raise ValueError(f'cannot locate {what} in the serialised message')
    return at


class Patcher:
    """patch(sec, nanosec, *fields) -> the CDR bytes of `msg` with header.stamp and each named
    numeric field (an attribute path such as 'proximity' or 'twist.angular.z', typecode 'f' or
    'd'; an array or a scalar) replaced; each field as bytes of the right length."""

    def __init__(self, msg, fields=()):
        probe = copy.deepcopy(msg)
        probe.header.stamp.sec, probe.header.stamp.nanosec = _PROBE_STAMP
        self.fields = []
        for k, (name, code) in enumerate(fields):
            *path, last = name.split('.')
            owner = probe
            for part in path:
                owner = getattr(owner, part)
            scalar = isinstance(getattr(owner, last), float)
            n = 1 if scalar else len(getattr(owner, last))
            width = 4 if code == 'f' else 8
            values = [1000.5 + 17 * k + i for i in range(n)]
            setattr(owner, last, values[0] if scalar else values)
            self.fields.append((name, struct.pack(f'<{n}{code}', *values), n * width))
        data = serialize_message(probe)
        if data[:2] != b'\x00\x01':
            raise ValueError('not little-endian CDR')
        self.stamp_at = _find_once(data, _STAMP.pack(*_PROBE_STAMP), 'header.stamp')
        self.field_at = [(_find_once(data, pattern, name), size)
                         for name, pattern, size in self.fields]
        self.template = bytes(data)

    def patch(self, sec, nanosec, *fields):
        buf = bytearray(self.template)
        _STAMP.pack_into(buf, self.stamp_at, sec, nanosec)
        for (at, size), raw in zip(self.field_at, fields):
            if len(raw) != size:
                raise ValueError(f'field of {len(raw)} bytes where {size} belong')
            buf[at:at + size] = raw
        return bytes(buf)
