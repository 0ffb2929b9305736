"""What a robot does with an IR reading, judged by its stamp alone: the driver's time base, without
ROS. Unit-tested in tests/test_stamps.py; robot_node.py acts on the verdicts.

- the same stamp again: the driver repeated the reading (a lockstep simulator re-publishing, or a
  lost command): answer it again with the last command;
- a stamp further back than `reset_steps` control steps: a new time base (the driver or the
  simulator restarted): the evaluation in progress restarts;
- a smaller step back: an out-of-order reading, rejected;
- a gap of more than `gap_steps` control steps since the last reading: readings were lost, the
  evaluation in progress restarts;
- before `start_time`: stand still (loosely synchronised starts).
"""
from dataclasses import dataclass

STEP, REPEAT, OLD, STAND_STILL = 'step', 'repeat', 'old', 'stand_still'


@dataclass(frozen=True)
class Verdict:
    action: str                 # STEP, REPEAT, OLD or STAND_STILL
    restart: str = ''           # '', 'time_base' or 'gap': restart the evaluation first
    seconds: float = 0.0        # how far time went back / how long readings were missing [s]


class StampGuard:
    def __init__(self, control_dt, start_time=0.0, reset_steps=4, gap_steps=2.5):
        self.dt_ns = float(control_dt) * 1e9
        self.start_ns = float(start_time) * 1e9
        self.reset_steps, self.gap_steps = reset_steps, gap_steps
        self.last = None            # stamp of the last reading taken [ns]

    def check(self, stamp):
        """The verdict on a reading stamped `stamp` [ns]; a reading that is not OLD or REPEAT
        becomes the last one."""
        restart, seconds = '', 0.0
        if self.last is not None:
            if stamp == self.last:
                return Verdict(REPEAT)
            if stamp < self.last - self.reset_steps * self.dt_ns:
                restart, seconds = 'time_base', (self.last - stamp) * 1e-9
                self.last = None
            elif stamp < self.last:
                return Verdict(OLD)
        if self.last is not None and stamp - self.last > self.gap_steps * self.dt_ns:
            restart, seconds = 'gap', (stamp - self.last) * 1e-9
        self.last = stamp
        return Verdict(STAND_STILL if stamp < self.start_ns else STEP, restart, seconds)
