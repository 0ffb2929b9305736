"""Per-control-step work of n robots: controller, performance scoring, segment timing.

The robot node runs one of these with n = 1 on its own readings; the headless runner runs
one with n = team size on the simulated world. Same code, same numbers.

Protocol, for each reading k a robot receives (the IR readings of step k):
  1. the reading is added to the robot's performance sums, with the wheel speeds the robot
     commanded at reading k - 1 (clipped to +-max_speed): V and dv score what the controller
     drives, not what the wheels measure (slip moves the body, not the score; paper Sec. 6);
  2. a segment that started at reading s ends at reading s + K (K = segment_steps): an
     evaluation is scored on readings s+1 .. s+K, i.e. on the K readings that follow its K
     commands; the agent then gives the next segment, which starts at this same reading;
  3. the command for this reading is computed (controller, constant shuffle speeds, or 0).
"""
import numpy as np

from .agent import segment_steps
from dpso_common.khepera import NUM_SENSORS

from .controller import NUM_WEIGHTS, ControllerBank
from .performance import PerformanceAccumulator


class SwarmStepper:
    def __init__(self, schedules, dt, max_speed, start_readings=None):
        """schedules: one Agent or FixedSchedule per robot (anything with start()/finish()).
        start_readings: per robot, the reading (0-based) at which its schedule starts (loosely
        synchronised robots); until then it is sent 0 and scores nothing. Default: all at 0."""
        self.schedules = list(schedules)
        self.n = len(self.schedules)
        self.start_at = (np.zeros(self.n, dtype=np.int64) if start_readings is None
                         else np.asarray(start_readings, dtype=np.int64).reshape(self.n))
        if np.any(self.start_at < 0):
            raise ValueError('start_readings must be >= 0')
        self._pending = sorted(set(int(k) for k in self.start_at))   # readings that start robots
        self.reading = 0          # readings received so far
        self.dt = float(dt)
        self.bank = ControllerBank(np.zeros((self.n, NUM_WEIGHTS)), max_speed)
        self.acc = PerformanceAccumulator(self.n, max_speed)
        self.segments = [None] * self.n
        self.count = np.zeros(self.n, dtype=np.int64)     # readings since segment start
        self.length = np.zeros(self.n, dtype=np.int64)    # readings a segment lasts
        self._is_eval = np.zeros((self.n, 1), dtype=bool)   # evaluate: controller command
        self._fixed_cmd = np.zeros((self.n, 2))             # shuffle speeds, or 0 (done)
        self._scored = np.zeros((self.n, 2))                # last command, clipped [m/s]
        self.max_speed = float(max_speed)
        self._left = 1 << 62      # readings until the next segment end (min over robots)

    def _begin(self, i, seg):
        self.segments[i] = seg
        self.count[i] = 0
        self.length[i] = segment_steps(seg.duration, self.dt) if seg.kind != 'done' else 0
        self.acc.reset(i)
        self._is_eval[i, 0] = seg.kind == 'evaluate'
        self._fixed_cmd[i] = seg.wheel_speeds if seg.kind == 'shuffle' else (0.0, 0.0)
        if seg.kind == 'evaluate':
            self.bank.set_weights(i, seg.weights)
            self.bank.reset(i)

    def _update_left(self):
        live = self.length > 0
        self._left = int((self.length[live] - self.count[live]).min()) if live.any() else 1 << 62

    def restart_segment(self, i):
        """Discard robot i's segment in progress (e.g. sensor data went missing) and redo it."""
        if self.segments[i] is not None:
            self._begin(i, self.segments[i])
            self._update_left()

    def replace_segment(self, i, seg):
        """Robot i leaves its segment in progress for `seg` (a robot that realigned), which
        starts at the reading just taken. Returns robot i's command for that reading (seg's:
        shuffle speeds, or 0) [m/s]."""
        self._begin(i, seg)
        self._update_left()
        m = self.max_speed
        self._scored[i] = np.clip(self._fixed_cmd[i], -m, m)
        return self._fixed_cmd[i].copy()

    def skip_readings(self, i, k):
        """k readings of robot i were lost (a bridged gap): they count as elapsed in its
        segment, unscored; the segment ends at the next reading at the latest."""
        if self.length[i] > 0 and k > 0:
            self.count[i] = min(self.count[i] + int(k), self.length[i] - 1)
            self._update_left()

    def on_readings(self, ir):
        """One reading per robot: ir (n, 9) in [0, 1].

        Returns (commands (n, 2) [m/s], events [(robot index, Event)], repositions [robot
        index]: robots whose new shuffle asks for a random reposition before the next step)."""
        ir = np.asarray(ir, dtype=float).reshape(self.n, NUM_SENSORS)
        events, repositions = [], []
        k = self.reading
        self.reading += 1
        if k > 0:
            self.acc.add(self._scored, ir)
            self.count += 1
            self._left -= 1
            ending = () if self._left > 0 else \
                np.flatnonzero((self.count >= self.length) & (self.length > 0))
            perf = self.acc.performance() if len(ending) else None
            for i in ending:
                seg = self.segments[i]
                score = float(perf[i]) if seg.kind == 'evaluate' else None
                nxt, ev = self.schedules[i].finish(score)
                for e in ev:
                    if e.kind == 'evaluated':       # readings scored (a bridged gap: fewer)
                        e.data['steps'] = int(self.acc.steps[i])
                events += [(int(i), e) for e in ev]
                self._begin(i, nxt)
                if nxt.kind == 'shuffle' and nxt.reposition:
                    repositions.append(int(i))
            if len(ending):
                self._update_left()
        if self._pending and self._pending[0] == k:
            self._pending.pop(0)
            for i in np.flatnonzero(self.start_at == k):
                seg, ev = self.schedules[i].start()
                events += [(int(i), e) for e in ev]
                self._begin(int(i), seg)
                if seg.kind == 'shuffle' and seg.reposition:
                    repositions.append(int(i))
            self._update_left()
        m = self.max_speed
        if self.n == 1:     # a robot node: floats, the same numbers (see the bank); outside an
            # evaluation its network is not stepped: its state is reset when the next begins
            cmd = self.bank.step_one(ir) if self._is_eval[0, 0] else self._fixed_cmd[0].tolist()
            self._scored[0] = [min(max(c, -m), m) for c in cmd]
            return np.array([cmd], dtype=float), events, repositions
        v = self.bank.step(ir)
        # controller output while evaluating, constant shuffle speeds, or 0 when done (a new array)
        cmd = np.where(self._is_eval, v, self._fixed_cmd)
        np.minimum(np.maximum(cmd, -m, out=self._scored), m, out=self._scored)
        return cmd, events, repositions

    @property
    def readings_to_next_end(self):
        """Readings until the next segment end: 1 means the next reading ends a segment."""
        return self._left

    def done(self):
        return all(s is not None and s.kind == 'done' for s in self.segments)

    def current_performance(self, i):
        return float(self.acc.performance()[i]) if self.segments[i].kind == 'evaluate' else 0.0
