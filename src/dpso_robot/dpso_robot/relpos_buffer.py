"""Relative-positioning measurements buffered by stamp, without ROS (robot_node.py feeds it;
tests/test_relpos_buffer.py). At the end of a segment the robot uses the measurement in force
at that reading: the latest one stamped at or before it, if it is at most `max_age` s older
than the reading. An older one is stale: its robots are no neighbours any more (Models A and B
then find none, and a particle moves on its own best alone), as the board has lost them."""
from collections import OrderedDict


class RangeBuffer:
    def __init__(self, kept=32, max_age=float('inf')):
        self.kept = int(kept)
        self.max_age_ns = float(max_age) * 1e9
        self._m = OrderedDict()          # stamp [ns] -> {robot id: range [m]}, oldest first

    def add(self, stamp, ranges):
        """A measurement stamped `stamp` [ns]. One older than the newest kept is a new time
        base (the board or the simulator restarted): what was kept goes. Returns True then."""
        reset = bool(self._m) and stamp < next(reversed(self._m))
        if reset:
            self._m.clear()
        self._m[stamp] = dict(ranges)
        while len(self._m) > self.kept:
            self._m.popitem(last=False)
        return reset

    def latest_at(self, stamp):
        """(stamp [ns], ranges) of the latest measurement at or before `stamp`, or None."""
        for t in reversed(self._m):
            if t <= stamp:
                return t, self._m[t]
        return None

    def in_force(self, stamp):
        """The ranges in force at `stamp` [ns]: (ranges, age [s]); ranges None when there is no
        measurement yet or the latest is older than max_age (age then says how old, or None)."""
        got = self.latest_at(stamp)
        if got is None:
            return None, None
        age = stamp - got[0]
        return (got[1] if age <= self.max_age_ns else None), age * 1e-9
