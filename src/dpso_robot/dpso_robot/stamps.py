"""What a robot does with an IR reading, judged by its stamp alone: the driver's time base, without
ROS. Unit-tested in tests/test_stamps.py; robot_node.py acts on the verdicts.

- the same stamp again: the driver repeated the reading (a lockstep simulator re-publishing, or a
  lost command): answer it again with the last command;
- a stamp more than `future_tolerance` s ahead of the receiver's clock (when it has one): FUTURE,
  rejected (a driver with a wrong clock; one such reading would otherwise end the evaluation);
- a stamp further back than `reset_steps` control steps: a new time base (the driver or the
  simulator restarted): the evaluation in progress restarts;
- a smaller step back: an out-of-order reading, rejected;
- a gap of more than `gap_steps` control steps since the last reading: readings were lost. Up to
  `max_gap` s the gap is bridged (the evaluation goes on, the missing readings count as elapsed
  and are not scored); a longer one restarts the evaluation in progress;
- before `start_time`: stand still (loosely synchronised starts).
"""
from dataclasses import dataclass

STEP, REPEAT, OLD, FUTURE, STAND_STILL = 'step', 'repeat', 'old', 'future', 'stand_still'


@dataclass(frozen=True)
class Verdict:
    action: str                 # STEP, REPEAT, OLD, FUTURE or STAND_STILL
    restart: str = ''           # '', 'time_base' or 'gap': restart the evaluation first
    seconds: float = 0.0        # how far time went back / how long readings were missing [s]
    bridged: int = 0            # readings missing in a bridged gap (the evaluation goes on)


def in_future(stamp, now, tolerance):
    """Is `stamp` [ns] more than `tolerance` [s] ahead of the receiver's clock `now` [ns]?
    now None or 0 (a sim clock that has not started) is no clock: never."""
    return bool(now) and stamp > now + tolerance * 1e9


class StampGuard:
    def __init__(self, control_dt, start_time=0.0, reset_steps=4, gap_steps=2.5, max_gap=0.0,
                 future_tolerance=float('inf')):
        """max_gap [s]: the longest gap bridged (0: none, every gap restarts the evaluation);
        future_tolerance [s]: how far ahead of the receiver's clock a stamp may be."""
        self.dt_ns = float(control_dt) * 1e9
        self.start_ns = float(start_time) * 1e9
        self.reset_steps, self.gap_steps = reset_steps, gap_steps
        self.max_gap_ns = float(max_gap) * 1e9
        self.future_tolerance = float(future_tolerance)
        self.last = None            # stamp of the last reading taken [ns]

    def check(self, stamp, now=None):
        """The verdict on a reading stamped `stamp` [ns], the receiver's clock at `now` [ns]
        (None: unknown); a reading that is not OLD, FUTURE or REPEAT becomes the last one."""
        restart, seconds, bridged = '', 0.0, 0
        if in_future(stamp, now, self.future_tolerance):
            return Verdict(FUTURE, seconds=(stamp - now) * 1e-9)
        if self.last is not None:
            if stamp == self.last:
                return Verdict(REPEAT)
            if stamp < self.last - self.reset_steps * self.dt_ns:
                restart, seconds = 'time_base', (self.last - stamp) * 1e-9
                self.last = None
            elif stamp < self.last:
                return Verdict(OLD)
        if self.last is not None and stamp - self.last > self.gap_steps * self.dt_ns:
            gap = stamp - self.last
            seconds = gap * 1e-9
            if gap <= self.max_gap_ns:
                bridged = max(1, int(round(gap / self.dt_ns)) - 1)
            else:
                restart = 'gap'
        self.last = stamp
        return Verdict(STAND_STILL if stamp < self.start_ns else STEP, restart, seconds, bridged)
