"""When the simulated world may take its next step: the lockstep protocol of arena_sim, without
ROS and without the world. The node feeds it the robots' commands (who, which step's stamp, wall
time) and its watchdog ticks; it answers with what to do. Unit-tested in tests/test_lockstep.py.

Lockstep: the world goes from step k to k+1 as soon as every active, live robot has answered
step k's readings with a command stamped with step k's stamp. A robot that has not answered after
`step_timeout` wall seconds is marked silent (treated as stopped, no longer waited for) until it
commands again; before that, every `owed_republish` s, the robots still owed get their readings
again (a reading lost on the way, a robot restarted since it went out: they answer it then).
Before the start, step 0 is re-published every `startup_republish` s until every
active robot has answered, or `startup_timeout` passes (the missing ones start silent). When no
active robot is live the world pauses and re-publishes every `paused_republish` s.
Realtime: the world starts as in lockstep, then steps on a timer; a robot whose last command is
older than `cmd_timeout` is treated as stopped (nobody is waited for: step_timeout plays no part).
"""
from dataclasses import dataclass, field

import numpy as np

ACCEPTED, STALE, FUTURE = 'accepted', 'stale', 'future'


@dataclass
class Tick:
    """What the watchdog must do now."""
    start_missing: list = None       # start without these robots (startup_timeout), if not None
    republish: bool = False          # re-publish the current readings
    remind: list = field(default_factory=list)     # robots owed the step: their readings again
    silenced: list = field(default_factory=list)   # robots just marked silent


class Lockstep:
    def __init__(self, n, step_timeout, startup_timeout, now, startup_republish=0.1,
                 paused_republish=0.5, owed_republish=0.5, started=False, cmd_timeout=1.0):
        self.step_timeout, self.startup_timeout = float(step_timeout), float(startup_timeout)
        self.cmd_timeout = float(cmd_timeout)
        self.startup_republish, self.paused_republish = startup_republish, paused_republish
        self.owed_republish = owed_republish
        self.last_remind = now
        self.answered = np.zeros(n, dtype=bool)     # answered the current step
        self.live = np.ones(n, dtype=bool)          # not marked silent
        self.last_cmd_wall = np.full(n, now)        # realtime: wall time of the latest command
        self.started = started
        self.stamp_ns = 0                           # the current step's stamp
        self.wall0 = self.step_wall = self.last_republish = now
        self.stale_commands = 0
        self._driving = None        # active & live, as may_step last counted it (None: recount)
        self._active_key = b''      # the active flags it was counted for
        self._owed = 0              # of those, how many have not answered the current step
        self._any_driving = False   # whether anyone drives at all

    # --- commands ---------------------------------------------------------------------
    def command(self, i, stamp_ns, now):
        """(verdict, came_back) of robot i's command stamped stamp_ns: ACCEPTED (it answers the
        current step: use it), STALE (an earlier step's, ignored) or FUTURE (a later step's:
        invalid, reject it). came_back: a silent robot is alive again (not for FUTURE)."""
        if stamp_ns > self.stamp_ns:
            return FUTURE, False
        if stamp_ns == self.stamp_ns:
            if self._driving is not None and not self.answered[i] and self._driving[i]:
                self._owed -= 1
            self.answered[i] = True
            verdict = ACCEPTED
        else:
            self.stale_commands += 1
            verdict = STALE
        return verdict, self._revive(i)

    def realtime_command(self, i, now):
        """came_back of robot i commanding in realtime mode (always use the command)."""
        self.last_cmd_wall[i] = now
        return self._revive(i)

    def _revive(self, i):
        if self.live[i]:
            return False
        self.live[i] = True
        self._driving = None
        return True

    # --- stepping ---------------------------------------------------------------------
    def everyone_answered(self, active):
        return bool(np.all(self.answered | ~active))

    def waiting_for(self, active):
        return active & self.live & ~self.answered

    def may_step(self, active):
        """Started, someone active and live to drive the world, and nobody still owed.

        Asked at every command: the robots that drive and how many of them are still owed
        are counted once per step (again when `active` or who is live changes), then each
        command that answers counts down; no array operation for the commands in between."""
        if not self.started:
            return False
        key = active.tobytes()
        if self._driving is None or key != self._active_key:
            self._driving = active & self.live
            self._active_key = key
            self._owed = int(np.count_nonzero(self._driving & ~self.answered))
            self._any_driving = bool(self._driving.any())
        return self._any_driving and self._owed == 0

    def stepped(self, stamp_ns, now):
        """The world took a step; its readings (stamped stamp_ns) went out at `now`."""
        self.stamp_ns = stamp_ns
        self.answered[:] = False
        self._driving = None
        self.step_wall = self.last_remind = now

    # --- watchdog ---------------------------------------------------------------------
    def tick(self, now, active):
        t = Tick()
        if not self.started:
            if now - self.wall0 >= self.startup_timeout:
                missing = np.flatnonzero(active & ~self.answered)
                self.live[missing] = False
                self._driving = None
                t.start_missing = missing.tolist()
            elif now - self.last_republish >= self.startup_republish:
                t.republish, self.last_republish = True, now
            return t
        if not np.any(active & self.live):           # paused: remind everyone
            if now - self.last_republish >= self.paused_republish:
                t.republish, self.last_republish = True, now
            return t
        late = self.waiting_for(active)
        if not late.any():
            return t
        if now - self.step_wall >= self.step_timeout:
            self.live[late] = False
            self._driving = None
            t.silenced = np.flatnonzero(late).tolist()
            self.last_republish = now
        elif now - self.last_remind >= self.owed_republish:
            t.remind, self.last_remind = np.flatnonzero(late).tolist(), now
        return t

    def realtime_silenced(self, now):
        """Realtime mode: robots whose commands stopped for cmd_timeout, marked silent now."""
        silent = (now - self.last_cmd_wall > self.cmd_timeout) & self.live
        self.live[silent] = False
        self._driving = None
        return np.flatnonzero(silent).tolist()
