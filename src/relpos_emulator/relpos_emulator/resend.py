"""When the emulator sends its latest round again, without ROS (relpos_node.py asks;
tests/test_relpos_node.py). The round's messages are best effort, and in lockstep a robot at a
segment end holds its reading until the round due then has come: a lost one would stall the
world until the robot's lockstep_wait ran out and break the run. The world stands still only
while someone is waited for, so when no poses have come for `period` wall s the latest round goes
out again, every `period` s, until the poses come again (a robot that has it takes the repeat as
the same measurement). While the world moves, nothing is sent twice."""


class Resend:
    def __init__(self, period, now):
        self.period = float(period)
        self.heard = self.sent = now       # wall s of the latest poses, of the latest resend

    def poses(self, now):
        """Poses came (a round may have gone out)."""
        self.heard = now

    def due(self, now):
        """Whether the latest round goes out again now."""
        if now - self.heard < self.period or now - self.sent < self.period:
            return False
        self.sent = now
        return True
