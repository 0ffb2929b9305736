"""The simulator's true poses of a run, per phase, for trajectories.png / arena.gif and the run's
timing. Each phase's simulator writes its own pose file (arena_sim.pose_file, parameter
`pose_log`) into OUT/poses/<phase>.f64; nothing is received per step. A phase whose simulator
restarted keeps only its latest time base, as the robots do.
"""
import os

import numpy as np
from arena_sim import pose_file


class PoseLog:
    def __init__(self, directory):
        self.directory = directory

    def path(self, phase):
        """The pose file the simulator of `phase` writes."""
        return os.path.join(self.directory, f'{phase}.f64')

    def _latest(self, phase):
        bases = pose_file.read(self.path(phase))
        return bases[-1] if bases else None

    def track(self, phases):
        """{phase: (t (T,) [s], poses (T, n, 3) [m, m, rad])} of the phases asked for that have
        poses."""
        out = {}
        for phase in phases:
            got = self._latest(phase)
            if got is not None:
                out[phase] = (got[0], got[2])
        return out

    def timing(self, phase):
        """(wall time [s, monotonic] of the first step after step 0, sim s, wall s from then to
        the last step) of a phase, or None before two steps. Step 0 is written at start-up,
        before the robots answer; the next row is the first simulated step."""
        got = self._latest(phase)
        if got is None or len(got[0]) < 3:
            return None
        t, wall, _ = got
        return float(wall[1]), float(t[-1] - t[1]), float(wall[-1] - wall[1])

    def step_walls(self, phase):
        """Wall seconds each simulated step of a phase took (from the first step after step 0
        on: the rows' wall times, differenced), or None before three steps."""
        got = self._latest(phase)
        if got is None or len(got[0]) < 3:
            return None
        return np.diff(got[1][1:])


def stalls(step_walls, over=3.0):
    """(median step [s], steps that took more than `over` x the median, the share of the
    phase's wall time above the median that those steps hold): where a lockstep run's time goes
    beyond its plain steps (segment ends, statuses, a slow robot)."""
    w = np.asarray(step_walls, dtype=float)
    med = float(np.median(w))
    slow = w > over * med
    total = float(w.sum())
    return med, int(slow.sum()), float((w[slow] - med).sum() / total) if total > 0 else 0.0
