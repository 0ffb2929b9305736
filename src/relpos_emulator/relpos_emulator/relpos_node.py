"""ROS 2 front end of the emulated relative-positioning board (``model.py`` does the maths).

Subscribes ``/arena_sim/true_poses`` (dpso_interfaces/TruePoses, reliable keep last 10, as the
simulator publishes it) and, at ``relpos_rate`` Hz of SIM time, runs one measurement round
(:func:`relpos_emulator.model.measure`) and publishes, for each robot ``i``,
``robot_<i>/relative_positions`` (dpso_interfaces/RelativePositions, sensor-data QoS), stamped
with the poses' stamp, to the robots that someone subscribes to (checked every 0.5 wall s; lbest
robots do not). Every round is measured all the same, so the noise streams do not depend on who
listens. When no poses have come for 0.5 wall s (the world waits for someone), the latest round's
messages go out again every 0.5 s to the robots that listen then, one discovered only after the
round was measured included (``resend.py``: a lost one would otherwise hold a lockstep robot at
its segment end until its ``lockstep_wait`` ran out); no new round is measured for it.

Timing: rounds are due at sim times ``k / relpos_rate``; the first poses message whose stamp
reaches or passes a due time is measured (one round, even if several were due, e.g. when
poses_every is large). So in lockstep the board runs at exactly ``relpos_rate`` Hz of sim time
whatever the wall speed. A stamp earlier than the last measured one (simulator restarted)
restarts the schedule, and so does the node's sim time going back (a restarted simulator's
/clock comes before its poses): the old time base's round is then not sent again (it would reach
robots already on the new clock as a measurement from their future).

Malformed poses (array lengths that differ, non-finite values, duplicate ids) are rejected with a
throttled warning and counted; they never stop the node.
"""
from __future__ import annotations

import array
import math
import time

import numpy as np
from dpso_common import diagnostics, seeds
from dpso_common.background import BackgroundWriter
from dpso_common.params import declare
from dpso_common.rejections import RejectionLog
from dpso_common.spin import run_node
from rclpy.clock import Clock, ClockType, JumpThreshold
from rclpy.duration import Duration
from rclpy.node import Node
from rclpy.qos import QoSProfile, QoSReliabilityPolicy, qos_profile_sensor_data

from dpso_interfaces.msg import RelativePositions, TruePoses


from .model import RelPosConfig, measure
from .resend import Resend
from .spec import SPEC

RELIABLE_10 = QoSProfile(depth=10, reliability=QoSReliabilityPolicy.RELIABLE)
# true poses: a deep history, so that an emulator that falls behind the lockstep for a moment
# loses no step (a lost step is a lost relative-positioning round)
POSES_QOS = QoSProfile(depth=1000, reliability=QoSReliabilityPolicy.RELIABLE)
LISTENERS_PERIOD = 0.5    # wall s between checks of who subscribes
RESEND_PERIOD = 0.5       # wall s without poses after which the latest round goes out again


class BadPoses(ValueError):
    def __init__(self, reason, text):
        super().__init__(text)
        self.reason = reason


def validate_poses(msg: TruePoses):
    """(ids, poses (n, 3), active) from a TruePoses message; BadPoses (a ValueError with a
    .reason: poses_length_mismatch, poses_duplicate_ids, poses_non_finite) when malformed."""
    n = len(msg.ids)
    lens = {'x': len(msg.x), 'y': len(msg.y), 'theta': len(msg.theta), 'active': len(msg.active)}
    if any(v != n for v in lens.values()):
        raise BadPoses('poses_length_mismatch', f'array lengths differ: ids {n}, ' +
                         ', '.join(f'{k} {v}' for k, v in lens.items()))
    ids = np.asarray(msg.ids, dtype=int)
    if len(set(ids.tolist())) != n:
        raise BadPoses('poses_duplicate_ids', 'duplicate ids')
    poses = np.column_stack([np.asarray(msg.x, dtype=float), np.asarray(msg.y, dtype=float),
                             np.asarray(msg.theta, dtype=float)]).reshape(n, 3)
    if not np.all(np.isfinite(poses)):
        raise BadPoses('poses_non_finite', 'non-finite pose values')
    return ids, poses, np.asarray(msg.active, dtype=bool).reshape(n)


class RelPosEmulator(Node):

    def __init__(self):
        super().__init__('relpos_emulator')
        p = declare(self, SPEC)
        self.n, self.rate = p['robots'], p['relpos_rate']
        self.rejections = RejectionLog(p['rejections_file'] or None, writer=BackgroundWriter(),
                                       node='relpos_emulator')
        self.cfg = RelPosConfig(max_range=p['relpos_max_range'],
                                range_noise=p['relpos_range_noise'],
                                bearing_noise=math.radians(p['relpos_bearing_noise_deg']),
                                occlusion=p['occlusion'], body_radius=p['body_radius'])
        self.rng = seeds.relpos_rng(p['seed'])
        self.period_ns = 1e9 / self.rate
        self.last_round = None          # index k of the last round measured (due at k / rate)
        self.last_stamp_ns = None
        self.rejected = 0
        self.rounds = 0
        self.sent = []                  # (robot id, message) of the latest round
        self.resend = Resend(RESEND_PERIOD, time.monotonic())
        self.rounds_resent = 0
        self.pubs = [self.create_publisher(RelativePositions, f'robot_{i}/relative_positions',
                                           qos_profile_sensor_data) for i in range(self.n)]
        self.frames = [f'robot_{i}/base_link' for i in range(self.n)]
        self.create_subscription(TruePoses, '/arena_sim/true_poses', self.on_poses, POSES_QOS)
        self.listened = [True] * self.n
        steady = Clock(clock_type=ClockType.STEADY_TIME)
        self.create_timer(LISTENERS_PERIOD, self.refresh_listeners, clock=steady)
        self.create_timer(RESEND_PERIOD / 5, self.on_resend_timer, clock=steady)
        self._jump = self.get_clock().create_jump_callback(JumpThreshold(
            min_forward=None, min_backward=Duration(nanoseconds=-1), on_clock_change=False),
            post_callback=lambda _jump: self.new_time_base('sim time went backwards'))
        diagnostics.publish_periodically(self, lambda: [diagnostics.status(
            'relpos_emulator', 'relpos_emulator', self.rejections.counts,
            self.rejections.write_errors, dict(rounds=self.rounds,
                                               rounds_resent=self.rounds_resent))])
        self.get_logger().info(f'{self.n} robots, {self.rate:g} Hz of sim time')

    def refresh_listeners(self):
        self.listened = [p.get_subscription_count() > 0 for p in self.pubs]

    def on_resend_timer(self):
        if self.sent and self.resend.due(time.monotonic()):
            self.rounds_resent += 1
            self.refresh_listeners()        # one matched since the round was measured gets it
            for i, m in self.sent:
                if self.listened[i]:
                    self.pubs[i].publish(m)

    def new_time_base(self, why):
        """The simulator restarted: the measurement schedule starts again, and the old time
        base's round is no one's any more."""
        if self.last_stamp_ns is None and not self.sent:
            return                      # nothing of an old time base (its clock came first)
        self.get_logger().info(f'{why}: measurement schedule restarted')
        self.last_round = self.last_stamp_ns = None
        self.sent = []

    def reject(self, why, reason='poses_malformed'):
        self.rejected += 1
        self.rejections.count(reason)
        self.get_logger().warning(f'rejected true_poses ({self.rejected} so far): {why}',
                                  throttle_duration_sec=5.0)

    def on_poses(self, msg: TruePoses):
        self.rejections.maybe_write()
        try:
            ids, poses, active = validate_poses(msg)
        except (ValueError, TypeError) as e:
            self.reject(str(e), getattr(e, 'reason', 'poses_malformed'))
            return
        self.resend.poses(time.monotonic())
        t_ns = int(msg.header.stamp.sec) * 1_000_000_000 + int(msg.header.stamp.nanosec)
        if self.last_stamp_ns is not None and t_ns < self.last_stamp_ns:
            self.new_time_base('the poses went back in sim time')
        self.last_stamp_ns = t_ns
        k = math.floor(t_ns / self.period_ns + 1e-9)
        if self.last_round is not None and k <= self.last_round:
            return
        self.last_round = k
        self.rounds += 1
        rows = measure(poses, self.cfg, self.rng, active)
        self.sent = []
        for m in rows:
            obs = int(ids[m.observer])
            if obs >= self.n:
                self.get_logger().warning(f'robot id {obs} >= robots ({self.n}): not published',
                                          throttle_duration_sec=10.0)
                continue
            out = RelativePositions()
            out.header.stamp = msg.header.stamp
            out.header.frame_id = self.frames[obs]
            out.robot_id = obs
            out.range_max = float(self.cfg.max_range)
            out.ids = array.array('H', ids[m.ids].astype(np.uint16).tobytes())
            out.ranges = array.array('f', m.ranges.astype(np.float32).tobytes())
            out.bearings = array.array('f', m.bearings.astype(np.float32).tobytes())
            if self.listened[obs]:
                self.pubs[obs].publish(out)
            self.sent.append((obs, out))     # every robot's: a resend goes to who listens then


def main(args=None):
    run_node(RelPosEmulator, args, on_exit=lambda n: n.rejections.close())


if __name__ == '__main__':
    main()
