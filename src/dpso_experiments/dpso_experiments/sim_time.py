"""The simulated time a run covered, from the stamps of the messages its monitor hears (pure;
tests/test_sim_time.py). Each phase has its own simulator, whose clock starts at 0; so does a
restarted simulator (scripts/run --on-child-exit restart), whose time is added to what the old
one covered. Messages of the dead simulator's time base still on their way (stamped at or
after its last stamp) count for nothing."""


class SimTime:
    def __init__(self):
        self.before = {}        # phase -> sim s covered by its earlier time bases
        self.latest = {}        # phase -> latest stamp of its current time base [s]
        self.last = 0.0         # the last stamp heard [s]
        self._old = {}          # phase -> after a restart: the old time base's latest stamp [s]

    def stamp(self, phase, t):
        """A message of `phase` stamped t [s]."""
        self.last = t
        old = self._old.get(phase)
        if old is not None:
            if t >= old:
                return          # the old time base's, late
            del self._old[phase]
        self.latest[phase] = max(self.latest.get(phase, 0.0), t)

    def new_time_base(self, phase):
        """The simulator of `phase` restarted: its clock starts again at 0."""
        self.before[phase] = self.of(phase)
        old = self.latest.get(phase, 0.0)
        if old:                 # nothing heard: nothing late to ignore
            self._old[phase] = old
        self.latest[phase] = 0.0
        self.last = 0.0

    def of(self, phase):
        """Sim s `phase` covered so far."""
        return self.before.get(phase, 0.0) + self.latest.get(phase, 0.0)

    def by_phase(self):
        return {p: self.of(p) for p in sorted(set(self.before) | set(self.latest))}
