"""The simulator's true poses of a run, per phase, for trajectories.png / arena.gif.

PoseLog keeps each phase's /arena_sim/true_poses messages as received (serialised: the
orchestrator takes one per control step, so it must cost next to nothing) and decodes only the
phases asked for, at the end. A phase whose sim time goes backwards (a restarted simulator)
keeps only its latest time base, as the robots do. The arrival times give a phase's speed
(timing()). subscribe() is the ROS glue.
"""
import time

import numpy as np


def _stamp(data):
    from rclpy.serialization import deserialize_message
    from dpso_interfaces.msg import TruePoses
    h = deserialize_message(data, TruePoses).header.stamp
    return h.sec + h.nanosec * 1e-9


class PoseLog:
    def __init__(self):
        self.raw = {}              # phase -> [serialised TruePoses]
        self.arrival = {}          # phase -> [monotonic wall time of each message, s]

    def add(self, phase, data):
        self.raw.setdefault(phase, []).append(data)
        self.arrival.setdefault(phase, []).append(time.monotonic())

    def timing(self, phase):
        """(wall time [s, monotonic] of the first step after step 0, sim s, wall s from then to
        the last message) of a phase, or None before two steps. Step 0 is published at start-up,
        before the robots answer; the next message is the first simulated step."""
        raw, wall = self.raw.get(phase, []), self.arrival.get(phase, [])
        if len(raw) < 3:
            return None
        t1, tn = _stamp(raw[1]), _stamp(raw[-1])
        return wall[1], tn - t1, wall[-1] - wall[1]

    def track(self, phases=None):
        """{phase: (t (T,) [s], poses (T, n, 3) [m, m, rad])} of the phases asked for (all by
        default); re-published steps once; a team size that changed keeps its last."""
        from rclpy.serialization import deserialize_message
        from dpso_interfaces.msg import TruePoses
        out = {}
        for phase, msgs in self.raw.items():
            if phases is not None and phase not in phases:
                continue
            ts, ps = [], []
            for data in msgs:
                m = deserialize_message(data, TruePoses)
                t = m.header.stamp.sec + m.header.stamp.nanosec * 1e-9
                if ts and (t < ts[-1] or len(m.x) != ps[-1].shape[0]):
                    ts, ps = [], []                 # a new time base or team
                elif ts and t == ts[-1]:
                    continue
                ts.append(t)
                ps.append(np.column_stack([m.x, m.y, m.theta]))
            if ts:
                out[phase] = (np.array(ts), np.array(ps))
        return out


def subscribe(node, log, phase_of):
    """Fill `log` from /arena_sim/true_poses on `node`; phase_of() names the phase now."""
    from rclpy.qos import QoSProfile, QoSReliabilityPolicy
    from dpso_interfaces.msg import TruePoses
    return node.create_subscription(
        TruePoses, '/arena_sim/true_poses', lambda data: log.add(phase_of(), data),
        QoSProfile(depth=1000, reliability=QoSReliabilityPolicy.RELIABLE), raw=True)
