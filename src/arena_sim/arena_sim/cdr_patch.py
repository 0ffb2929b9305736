"""CDR bytes of a message whose layout is fixed (frame id, joint names, array lengths), with its
stamp and numeric arrays written into a template instead of serialising the whole message
again: what the simulator's tap (dpso_common.tap) stores every step for every robot costs a
bytes copy, not a serialisation (7 to 24 us each on a 2-core VM). The offsets are found by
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
    """patch(sec, nanosec, *arrays) -> the CDR bytes of `msg` with header.stamp and each named
    array (attribute, typecode 'f' or 'd') replaced; arrays as bytes of the right length."""

    def __init__(self, msg, arrays=()):
        probe = copy.deepcopy(msg)
        probe.header.stamp.sec, probe.header.stamp.nanosec = _PROBE_STAMP
        self.arrays = []
        for k, (name, code) in enumerate(arrays):
            n = len(getattr(msg, name))
            width = 4 if code == 'f' else 8
            values = [1000.5 + 17 * k + i for i in range(n)]
            setattr(probe, name, values)
            self.arrays.append((name, struct.pack(f'<{n}{code}', *values), n * width))
        data = serialize_message(probe)
        if data[:2] != b'\x00\x01':
            raise ValueError('not little-endian CDR')
        self.stamp_at = _find_once(data, _STAMP.pack(*_PROBE_STAMP), 'header.stamp')
        self.array_at = [(_find_once(data, pattern, name), size)
                         for name, pattern, size in self.arrays]
        self.template = bytes(data)

    def patch(self, sec, nanosec, *arrays):
        buf = bytearray(self.template)
        _STAMP.pack_into(buf, self.stamp_at, sec, nanosec)
        for (at, size), raw in zip(self.array_at, arrays):
            if len(raw) != size:
                raise ValueError(f'array of {len(raw)} bytes where {size} belong')
            buf[at:at + size] = raw
        return bytes(buf)
