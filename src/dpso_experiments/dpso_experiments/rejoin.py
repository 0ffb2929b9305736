"""Whether a restarted child has rejoined the run (scripts/run --on-child-exit restart).

A child that is started again can come up deaf: Fast DDS 2.14's shared-memory transport lets a
new process take over the port of one killed a moment before while the other processes still
write to the old one (eProsima/Fast-DDS#5053, #5469; once in a CI run, the restarted robot
heard nothing for 10 minutes). Nothing inside the child can see that, so the orchestrator
watches what the monitor hears (`heard`: child name -> wall time it was last heard working):
- a restarted robot has rejoined once its learning status reaches the monitor (it read the
  simulator's readings, and its messages get out);
- a restarted simulator once any robot's status comes after its start (its readings reach the
  robots); it gets its own `startup_timeout` more (it waits that long for every robot before it
  starts, and one deaf robot keeps every status back: that robot is started again first);
- a restarted relative-positioning emulator once its /diagnostics report a measurement round
  it had not reported before (it hears the simulator's true poses); it needs the world to step,
  so its time runs only while no other child is owed a rejoin.
One that has not rejoined within `rejoin_timeout` wall seconds is killed and started again, at
most `max_retries` times.
"""
from dataclasses import dataclass, field

MAX_RETRIES = 3
EMULATOR = 'relpos_emulator'


def robot_of(name):
    """The robot id of a child named robot_<id>, else None."""
    head, _, tail = name.partition('_')
    return int(tail) if head == 'robot' and tail.isdigit() else None


@dataclass
class RejoinWatch:
    timeout: float                  # [s] wall time a restarted child has to rejoin (0 = off)
    sim_grace: float = 0.0          # [s] more for the simulator (its startup_timeout)
    max_retries: int = MAX_RETRIES
    pending: dict = field(default_factory=dict)     # name -> wall time its time began
    retries: dict = field(default_factory=dict)     # name -> starts again for not rejoining

    def restarted(self, name, now):
        """name was started again at wall time now (monotonic s)."""
        if self.timeout > 0 and (name in ('arena_sim', EMULATOR) or robot_of(name) is not None):
            self.pending[name] = now

    def clear(self):
        """The phase's children are gone: nobody is owed a rejoin."""
        self.pending.clear()

    def rejoined(self, name, heard):
        """heard: {child name: wall time it was last heard working (monotonic s)}."""
        since = self.pending[name]
        if name == 'arena_sim':
            return any(t > since for n, t in heard.items() if robot_of(n) is not None)
        return heard.get(name, float('-inf')) > since

    def overdue(self, now, heard):
        """The children still owed a rejoin `timeout` s after their start, in start order
        (the others that rejoined are let go)."""
        for name in [n for n in self.pending if self.rejoined(n, heard)]:
            del self.pending[name]
        if EMULATOR in self.pending and len(self.pending) > 1:
            self.pending[EMULATOR] = now        # the world may stand still: its time waits
        return [n for n, t in sorted(self.pending.items(), key=lambda kv: kv[1])
                if now - t >= self.allowed(n)]

    def allowed(self, name):
        """[s] of wall time name has to rejoin."""
        return self.timeout + (self.sim_grace if name == 'arena_sim' else 0.0)

    def retry(self, name):
        """Count a start again of name for not rejoining; False once max_retries are spent."""
        n = self.retries.get(name, 0)
        if n >= self.max_retries:
            return False
        self.retries[name] = n + 1
        return True
