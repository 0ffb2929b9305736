"""The swarm's current iteration, as a robot learns it from the particle bests it hears (pure;
tests/test_realign.py). A robot that fell behind (its link was cut, it restarted from a
checkpoint, its driver ran slow) realigns to it (Agent.realign) instead of drifting until the
others' iteration window rejects it.

Each other robot's latest broadcast counts: (iteration, stamp). The swarm's iteration is the
highest one that QUORUM other robots have reached (the one other robot of a team of two), so
that no single robot, lying or lost, moves anyone: a best is signed by its sender, who may only
speak for itself. The window of that iteration began at the newest of their stamps."""
QUORUM = 2


class SwarmProgress:
    def __init__(self, robot_id, robots):
        self.robot_id = int(robot_id)
        self.quorum = min(QUORUM, int(robots) - 1)
        self.latest = {}            # robot id -> [iteration, stamp [ns] or None (unknown)]
        self.highest = -1           # the highest iteration heard (an upper bound of current())

    def hear(self, robot_id, iteration, stamp):
        """Robot `robot_id` broadcast its bests of `iteration` at `stamp` [ns]."""
        r, it, stamp = int(robot_id), int(iteration), int(stamp)
        if r == self.robot_id:
            return
        old = self.latest.get(r)
        if old is None or it > old[0] or (it == old[0] and (old[1] is None or stamp > old[1])):
            self.latest[r] = [it, stamp]
            self.highest = max(self.highest, it)

    def new_time_base(self):
        """The clock restarted (the simulator did): the stamps heard so far mean nothing now."""
        for v in self.latest.values():
            v[1] = None

    def current(self):
        """(iteration, stamp [ns] or None): the highest iteration `quorum` other robots have
        broadcast, with the newest stamp among those that broadcast exactly it (None: none on
        the present time base); None before a quorum."""
        if self.quorum < 1 or len(self.latest) < self.quorum:
            return None
        target = sorted((v[0] for v in self.latest.values()), reverse=True)[self.quorum - 1]
        stamps = [s for i, s in self.latest.values() if i == target and s is not None]
        return target, (max(stamps) if stamps else None)
