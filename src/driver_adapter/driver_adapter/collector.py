"""One IrProximity per control step from one Range message per sensor (docs/DRIVER.md). No ROS.

Readings are grouped by stamp: readings whose stamps lie within `tolerance` of a step's first
stamp belong to that step, and the step's stamp is the earliest of them. A step is emitted when
every sensor has reported, or `timeout` after its first reading arrived, or when a newer step is
emitted first (steps leave in stamp order). A sensor missing from an emitted step takes its last
reading, for at most `max_hold` steps in a row; past that the step is dropped (not published: the
robot node sees a gap, and after more than 2.5 missing steps restarts its evaluation).
"""
from dataclasses import dataclass, field


@dataclass(eq=False)
class Step:
    stamp: int                          # [ns] the earliest stamp of its readings
    arrived: float                      # [s] when its first reading arrived (caller's clock)
    values: dict = field(default_factory=dict)      # sensor index -> proximity [0, 1]
    range_max: float = 0.0              # [m] the largest max_range of its readings
    proximity: tuple = None             # emitted: the readings in sensor order; None = dropped
    held: tuple = ()                    # emitted: the sensors that took their last reading


class StepCollector:
    def __init__(self, sensors, timeout, tolerance=0.0, max_hold=2, control_dt=0.064,
                 reset_steps=4, max_pending=4):
        self.sensors = int(sensors)
        self.timeout = float(timeout)               # [s]
        self.tol = int(round(float(tolerance) * 1e9))   # [ns]
        self.max_hold = int(max_hold)
        self.reset_ns = int(round(reset_steps * float(control_dt) * 1e9))
        self.max_pending = int(max_pending)
        self.pending = []                           # Steps in stamp order
        self.last_stamp = None                      # [ns] of the last step emitted
        self.last = [None] * self.sensors           # each sensor's last reading
        self.age = [0] * self.sensors               # steps since it was last measured

    def add(self, index, stamp, value, range_max, now):
        """A reading of sensor `index` at `stamp` [ns]: (steps emitted now, rejection reason)."""
        if not 0 <= index < self.sensors:
            raise IndexError(index)
        if self.last_stamp is not None and stamp <= self.last_stamp + self.tol \
                and not self._find(stamp):
            if stamp >= self.last_stamp - self.reset_ns:
                return [], 'range_late'             # its step has gone already
            self.pending.clear()                    # a new time base (the driver restarted)
            self.last_stamp = None
        step = self._find(stamp)
        if step is None:
            step = Step(stamp, now)
            self.pending.append(step)
            self.pending.sort(key=lambda s: s.stamp)
        if index in step.values:
            return [], 'range_duplicate'
        step.values[index] = float(value)
        step.range_max = max(step.range_max, float(range_max))
        if stamp < step.stamp:
            step.stamp = int(stamp)
            self.pending.sort(key=lambda s: s.stamp)
        out = []
        if len(step.values) == self.sensors:
            out = self._emit_through(step)
        while len(self.pending) > self.max_pending:
            out += self._emit_through(self.pending[0])
        return out, ''

    def expire(self, now):
        """Steps whose timeout has passed, with every older one: the steps emitted now."""
        out = []
        for step in list(self.pending):
            if now - step.arrived >= self.timeout and step in self.pending:
                out += self._emit_through(step)
        return out

    def _find(self, stamp):
        for s in self.pending:
            if abs(stamp - s.stamp) <= self.tol:
                return s
        return None

    def _emit_through(self, step):
        out = []
        while self.pending:
            s = self.pending.pop(0)
            out.append(self._emit(s))
            if s is step:
                break
        return out

    def _emit(self, s):
        values, held, ok = [], [], True
        for i in range(self.sensors):
            if i in s.values:
                self.last[i], self.age[i] = s.values[i], 0
                values.append(s.values[i])
                continue
            self.age[i] += 1
            if self.last[i] is None or self.age[i] > self.max_hold:
                ok = False
            values.append(self.last[i])
            held.append(i)
        self.last_stamp = s.stamp
        s.proximity = tuple(values) if ok else None
        s.held = tuple(held)
        return s
