"""When commands stop, stop the motors (docs/DRIVER.md). No ROS.

No command for `timeout` s (or none yet): a zero command is due at once and again every `timeout`
s until commands come back, so a driver that missed one stop, or has its own timeout, stays
stopped.
"""


class CommandWatchdog:
    def __init__(self, timeout):
        if not timeout > 0:
            raise ValueError(f'cmd_timeout must be > 0 s, got {timeout}')
        self.timeout = float(timeout)
        self.last_command = None        # [s] when the last command came (caller's clock)
        self.last_stop = None           # [s] when the last zero command was due
        self.stops = 0                  # zero commands sent

    def command(self, now):
        self.last_command = now
        self.last_stop = None

    def stop_due(self, now):
        """Must a zero command go out now? (Counts it when it must.)"""
        if self.last_command is not None and now - self.last_command < self.timeout:
            return False
        if self.last_stop is not None and now - self.last_stop < self.timeout:
            return False
        self.last_stop = now
        self.stops += 1
        return True
