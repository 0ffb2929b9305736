"""ROS 2 front end of the arena: serves :class:`arena_sim.world.World` the way real Khepera III
drivers would appear to robot nodes.  Thin glue only: physics and sensing live in ``world.py``.

Per robot ``i`` (namespace ``robot_<i>``, relative names):

* publishes ``robot_<i>/ir_proximity`` (dpso_interfaces/IrProximity) and ``robot_<i>/joint_states``
  (sensor_msgs/JointState, wheel joint velocities [rad/s]) every control step, sensor-data QoS
  (best effort, keep last 5), ``header.stamp`` = sim time at which the readings were taken;
  joint_states only while someone subscribes (checked every 0.5 wall s: the robot node does not,
  a recorder does);
* subscribes ``robot_<i>/cmd_vel`` (geometry_msgs/TwistStamped, best effort, keep last 20: it
  matches reliable and best-effort publishers alike).

Global: ``/clock`` (rosgraph_msgs/Clock, reliable keep last 10, which best-effort clock subscribers
such as rclpy's TimeSource also match), ``/arena_sim/true_poses`` (dpso_interfaces/TruePoses,
reliable keep last 10; for the relative-positioning emulator and monitoring only), services
``/arena_sim/randomize_pose``, ``/arena_sim/set_active`` and ``/arena_sim/set_obstacles``
(the changing arena: circular posts, ``World.set_obstacles``, landed after the step the request
names, before the repositions and the step, as the engine does; a bad layout is refused,
counted as ``bad_obstacles`` and changes nothing); ``/arena_sim/obstacles`` (latched) says
which posts stand since when.

With ``wait_for_recorder`` (``scripts/run --record``) lockstep starts only once the bag recorder
reports (latched ``/dpso_recorder/matched``) every sensor, pose, clock and cmd_vel stream matched;
with ``wait_for_obstacles`` N (``scripts/run --continuous``), once N set_obstacles requests came;
with ``wait_for_relpos`` (Models A and B), once the relative-positioning emulator subscribes to
the true poses, which then get step 0's poses (else a fast start could step past the emulator
unseen: no poses went out, no round came, and the robots waited at their first segment end).
If ``startup_timeout`` passes first, the world starts without what is missing; in lockstep
each missing robot, the obstacles and the emulator count as a break (``started_without``,
``started_without_obstacles``, ``started_without_relpos``), a missing recorder does not.

Modes
-----
``lockstep``: the world goes from step k to k+1 as soon as every active, live robot has answered
step k's readings with a cmd_vel stamped with step k's stamp (event driven, from the cmd_vel
callback).  A robot still owed after 0.5 wall s gets its reading again, every 0.5 s (a reading
lost, a robot restarted since: it answers then).  One that has not answered after
``step_timeout`` wall seconds is marked silent (logged, counted in ``lockstep_file``), treated as
stopped (0, 0) and no longer waited for, until it sends a command again.  At
startup step 0's readings are re-published every 0.1 s until every active robot has answered (or
``startup_timeout``).  When no active robot is live the simulation pauses and re-publishes the
current readings every 0.5 s until one answers.  Commands stamped with an earlier step are counted
and ignored (but show that a silent robot is alive again).
``realtime``: a wall timer steps every ``control_dt / realtime_factor`` with the latest commands; a
robot whose last command is older than ``cmd_timeout`` wall seconds is treated as stopped.  It
starts as lockstep does (step 0 re-published until every active robot answered, or
``startup_timeout``), so that a robot whose discovery is slow does not start behind the others.
The protocol itself (who is owed, who is silent, when to step) is ``arena_sim.lockstep``.

The node produces sim time, it does not use it.
"""

from __future__ import annotations

import array
import math
import time

import numpy as np
import rclpy
from dpso_common import cdr, diagnostics, qos, seeds
from dpso_common.background import BackgroundWriter
from dpso_common.cdr_patch import Patcher
from dpso_common.diff_drive import twist_to_wheels, wheel_to_joint_velocity
from dpso_common.params import declare
from dpso_common.rejections import LockstepLog, RejectionLog
from dpso_common.spin import run_node
from dpso_common.tap import TapWriter
from rclpy.node import Node
from rclpy.qos import (QoSDurabilityPolicy, QoSProfile, QoSReliabilityPolicy,
                       qos_profile_sensor_data)
from rclpy.serialization import deserialize_message, serialize_message

from builtin_interfaces.msg import Time
from geometry_msgs.msg import TwistStamped
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from std_msgs.msg import String

from dpso_interfaces.msg import IrProximity, Obstacles, TruePoses
from dpso_interfaces.srv import RandomizePose, SetActive, SetObstacles

from . import kernels
from .lockstep import ACCEPTED, FUTURE, Lockstep
from .obstacles import ObstacleError, check as check_obstacles
from .pose_file import PoseFileWriter
from .spec import SPEC
from .world import World, WorldConfig

RELIABLE_10 = QoSProfile(depth=10, reliability=QoSReliabilityPolicy.RELIABLE)
# commands: best effort, which matches the robots' reliable publishers. A reliable reader makes
# each robot's writer wake its Fast DDS event thread at every command (heartbeat timers): 0.13
# against 0.09 ms of a robot's CPU per step in a bare lockstep ping-pong. A command lost on
# the way is asked for again with the reading (lockstep), or superseded 64 ms later (realtime).
CMD_SUB = qos.SENSOR_SUB
# true poses: a deep history, so that an emulator that falls behind the lockstep for a moment
# loses no step (a lost step is a lost relative-positioning round)
POSES_QOS = QoSProfile(depth=1000, reliability=QoSReliabilityPolicy.RELIABLE)
WHEEL_JOINTS = ['left_wheel_joint', 'right_wheel_joint']
REPUBLISH_PERIOD = 0.5      # wall s between re-publications while paused
STARTUP_REPUBLISH = 0.1     # wall s between re-publications of step 0 (a robot that has just
                            # matched answers within this)
WATCHDOG_PERIOD = 0.025     # wall s of the timeout timer (lockstep)
# what a start may wait for besides the robots (maybe_start), as the log names it
AWAITED = {'recorder': 'the recorder', 'obstacles': 'the obstacles',
           'relpos': 'the relative-positioning emulator'}
# of those, what changes the run's numbers when absent: a lockstep start without it is a break
# (started_without_<key>); a bag without the recorder is incomplete, its run the same
CHANGES_THE_RUN = ('obstacles', 'relpos')
assert all(f'started_without_{k}' in LockstepLog.REASONS for k in CHANGES_THE_RUN)


def ns_to_time(ns: int) -> Time:
    return Time(sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000)


def time_to_ns(t) -> int:
    return int(t.sec) * 1_000_000_000 + int(t.nanosec)


class ArenaSim(Node):

    def __init__(self):
        super().__init__('arena_sim')
        p = declare(self, SPEC)
        self.n, self.mode = p['robots'], p['mode']
        self.step_timeout, self.startup_timeout = p['step_timeout'], p['startup_timeout']
        self.cmd_timeout = p['cmd_timeout']
        self.clock_every, self.poses_every = p['clock_every'], p['poses_every']
        self.max_steps, self.log_every = p['max_steps'], p['log_every']
        self.wait_for_recorder = p['wait_for_recorder']
        self.wait_for_obstacles, self.obstacle_requests = p['wait_for_obstacles'], 0
        self.wait_for_relpos = p['wait_for_relpos']
        arena, slip, ir_noise, dt = p['arena_size'], p['slip_noise'], p['ir_noise'], p['control_dt']
        substeps, ir_model, bumper = p['substeps'], p['ir_model'], p['bumper_radius']
        rtf, rej_file, pose_log = p['realtime_factor'], p['rejections_file'], p['pose_log']
        tap = p['tap']
        seed = seeds.final_test_seed(p['seed'], p['final_test'])

        self.cfg = WorldConfig(arena_size=arena, n_robots=self.n, slip_noise=slip,
                               ir_noise=ir_noise, control_dt=dt, substeps=substeps,
                               ir_model=ir_model, bumper_radius=bumper)
        self.world = World(self.cfg, seeds.world_rng(seed))
        self.compiled = p['compiled']     # True: load the kernels once stepping has begun
        self.teleport_rngs = [seeds.teleport_rng(seed, i) for i in range(self.n)]
        self.displace_rng = seeds.displace_rng(seed)
        self.dt_ns = int(round(dt * 1e9))

        n = self.n
        self.cmd = np.zeros((n, 2))                 # latest wheel command [m/s]
        self.invalid_commands = 0
        self.readings_resent = 0                    # to robots still owed a step's answer
        self.pending_teleports = set()
        self.pending_obstacles = []                 # (stamp ns, layout), in stamp order
        # non_finite_cmd_vel, future_cmd_vel (stale commands are counted apart: they are normal
        # after a step_timeout)
        self.writer = BackgroundWriter()                    # files: off the stepping path
        self.rejections = RejectionLog(rej_file or None, writer=self.writer, node='arena_sim')
        # lockstep: each robot not waited for makes the run differ from its seed's
        self.breaks = LockstepLog(p['lockstep_file'] or None, writer=self.writer,
                                  node='arena_sim')
        self.pose_file = PoseFileWriter(pose_log, n, self.writer) if pose_log else None
        self.tap = TapWriter(tap, self.writer) if tap else None
        if self.tap is not None:
            be, rel = ('best_effort', 'volatile', 5), ('reliable', 'volatile', 10)
            t = self.tap.topic
            self.tap_clock = t('/clock', 'rosgraph_msgs/msg/Clock', rel)
            self.tap_poses = t('/arena_sim/true_poses', 'dpso_interfaces/msg/TruePoses',
                               ('reliable', 'volatile', POSES_QOS.depth))
            self.tap_ir = [t(f'/robot_{i}/ir_proximity', 'dpso_interfaces/msg/IrProximity', be)
                           for i in range(n)]
            self.tap_js = [t(f'/robot_{i}/joint_states', 'sensor_msgs/msg/JointState', be)
                           for i in range(n)]
            self.tap_cmd = [t(f'/robot_{i}/cmd_vel', 'geometry_msgs/msg/TwistStamped', rel)
                            for i in range(n)]
        for log in (self.rejections, self.breaks):
            if log.load_error:
                self.get_logger().error(f'counts restart: {log.load_error}')
        self.done = False
        diagnostics.publish_periodically(self, lambda: [diagnostics.status(
            'arena_sim', 'arena_sim', self.rejections.counts, self.rejections.write_errors,
            dict(step=self.world.step_count, invalid_commands=self.invalid_commands,
                 readings_resent=self.readings_resent,
                 **{f'lockstep_{k}': v for k, v in self.breaks.counts.items()}))])

        self.ir_pubs, self.js_pubs = [], []
        for i in range(n):
            self.ir_pubs.append(self.create_publisher(
                IrProximity, f'robot_{i}/ir_proximity', qos_profile_sensor_data))
            self.js_pubs.append(self.create_publisher(
                JointState, f'robot_{i}/joint_states', qos_profile_sensor_data))
            # the bytes: read with struct (dpso_common.cdr), the tap stores them as they came
            self.create_subscription(TwistStamped, f'robot_{i}/cmd_vel',
                                     lambda d, i=i: self.on_cmd_bytes(i, d), CMD_SUB,
                                     raw=True)
        self.recorder_matched, self.recorder_since = set(), None
        if self.wait_for_recorder:
            self.create_subscription(String, '/dpso_recorder/matched', self.on_recorder_matched,
                                     QoSProfile(depth=1, reliability=QoSReliabilityPolicy.RELIABLE,
                                                durability=QoSDurabilityPolicy.TRANSIENT_LOCAL))
            # with a tap the recorder takes only the robots' own topics (statuses: volatile)
            self.recorder_needs = {f'/robot_{i}/learning_status' for i in range(n)} if \
                self.tap is not None else {'/clock', '/arena_sim/true_poses'} | {
                    f'/robot_{i}/{t}' for i in range(n)
                    for t in ('ir_proximity', 'joint_states', 'cmd_vel')}
        self.clock_pub = self.create_publisher(Clock, '/clock', RELIABLE_10)
        self.poses_pub = self.create_publisher(TruePoses, '/arena_sim/true_poses', POSES_QOS)
        requests = qos.services(n)
        self.create_service(RandomizePose, '/arena_sim/randomize_pose', self.on_randomize,
                            qos_profile=requests)
        self.create_service(SetActive, '/arena_sim/set_active', self.on_set_active,
                            qos_profile=requests)
        self.create_service(SetObstacles, '/arena_sim/set_obstacles', self.on_set_obstacles,
                            qos_profile=requests)
        self.obstacles_pub = self.create_publisher(Obstacles, '/arena_sim/obstacles',
                                                   qos.OBSTACLES)

        # Preallocated messages (fields are overwritten each step).
        self.ir_msgs = [IrProximity() for _ in range(n)]
        self.js_msgs = [JointState() for _ in range(n)]
        for i in range(n):
            self.ir_msgs[i].header.frame_id = f'robot_{i}/base_link'
            self.ir_msgs[i].range_max = float(self.cfg.ir_range)
            self.js_msgs[i].header.frame_id = f'robot_{i}/base_link'
            self.js_msgs[i].name = list(WHEEL_JOINTS)
            self.js_msgs[i].velocity = [0.0, 0.0]
        # the readings go out as bytes patched into a template (dpso_common.cdr_patch): no
        # message to convert each step; the tap stores the same bytes
        self.ir_patch = [Patcher(m, [('proximity', 'f')]) for m in self.ir_msgs]
        self.ir_prox = [bytes(36)] * n             # the latest readings, float32 bytes
        if self.tap is not None:
            self.js_patch = [Patcher(m, [('velocity', 'd')]) for m in self.js_msgs]

        self.log_wall, self.log_step = time.monotonic(), 0
        self.js_listened = [True] * n   # joint_states subscribed (refresh_listeners)
        self.sense()            # step 0's readings, computed once (re-publishing sends the same)
        self.publish_step(force=True)
        self.publish_obstacles()
        self.create_timer(REPUBLISH_PERIOD, self.refresh_listeners)
        self.lock = Lockstep(n, self.step_timeout, self.startup_timeout, time.monotonic(),
                             STARTUP_REPUBLISH, REPUBLISH_PERIOD, cmd_timeout=self.cmd_timeout)
        self.realtime_period = dt / rtf
        # both modes start alike: step 0 re-published until every robot answered it
        what = 'lockstep' if self.mode == 'lockstep' else f'realtime x{rtf:g}'
        self.get_logger().info(f'{what}, {n} robots, seed {seed}: waiting for every robot '
                               f'to answer step 0 (at most {self.startup_timeout:g} s)')
        self.create_timer(WATCHDOG_PERIOD, self.on_watchdog)

    # ------------------------------------------------------------------ world <-> messages
    def sense(self):
        w = self.world
        self.stamp_ns = w.step_count * self.dt_ns
        self.stamp = ns_to_time(self.stamp_ns)
        self.readings = w.ir_readings()
        self.wheels = w.wheel_speeds()
        self.poses = w.poses()
        self.active = w.active
        if self.pose_file is not None:
            self.pose_file.add(self.stamp_ns * 1e-9, time.monotonic(), self.poses)

    def close(self):
        """Last writes on shutdown."""
        if self.pose_file is not None:
            self.pose_file.flush()
        if self.tap is not None:
            self.tap.flush()
        self.rejections.close()
        self.breaks.close()
        self.writer.close()

    def publish_step(self, force=False):
        k = self.world.step_count
        stamp = self.stamp
        tap = self.tap
        if force or k % self.clock_every == 0:
            c = Clock(clock=stamp)
            self.clock_pub.publish(c)
            if tap is not None:
                tap.write(self.tap_clock, time.time_ns(), serialize_message(c))
        # true poses: for their subscribers (the relpos emulator; none in lbest runs) and the tap
        # (a publisher's matched count is what delivery goes by: 1 us, the message 24 us)
        if (force or k % self.poses_every == 0) and (
                tap is not None or self.poses_pub.get_subscription_count() > 0):
            self.publish_poses()
        joint = wheel_to_joint_velocity(self.wheels, self.cfg.wheel_radius)
        prox = self.readings.astype(np.float32)
        for i in range(self.n):
            if force or self.js_listened[i] or tap is not None:
                js = self.js_msgs[i]
                js.header.stamp = stamp
                js.velocity = array.array('d', joint[i].tobytes())
                if force or self.js_listened[i]:
                    self.js_pubs[i].publish(js)
                if tap is not None:          # the encoders' record, listened to or not
                    tap.write(self.tap_js[i], time.time_ns(), self.js_patch[i].patch(
                        stamp.sec, stamp.nanosec, joint[i].tobytes()))
            self.ir_prox[i] = p = prox[i].tobytes()
            data = self.ir_patch[i].patch(stamp.sec, stamp.nanosec, p)
            self.ir_pubs[i].publish(data)
            if tap is not None:
                tap.write(self.tap_ir[i], time.time_ns(), data)

    def publish_poses(self, record=True):
        """The true poses of the current step (and to the tap, if record)."""
        stamp, tap = self.stamp, (self.tap if record else None)
        m = TruePoses()
        m.header.stamp = stamp
        m.header.frame_id = 'arena'
        m.arena_size = float(self.cfg.arena_size)
        m.body_radius = float(self.cfg.body_radius)
        m.ids = array.array('H', range(self.n))
        m.x = array.array('d', self.poses[:, 0].tobytes())
        m.y = array.array('d', self.poses[:, 1].tobytes())
        m.theta = array.array('d', self.poses[:, 2].tobytes())
        m.active = [bool(a) for a in self.active]
        self.poses_pub.publish(m)
        if tap is not None:
            tap.write(self.tap_poses, time.time_ns(), serialize_message(m))

    def refresh_listeners(self):
        self.js_listened = [p.get_subscription_count() > 0 for p in self.js_pubs]

    def republish_readings(self, which=None):
        """The current readings again: every robot's and /clock, or (which) those robots'."""
        stamp = self.stamp
        tap = self.tap
        for i in (range(self.n) if which is None else which):
            data = self.ir_patch[i].patch(stamp.sec, stamp.nanosec, self.ir_prox[i])
            self.ir_pubs[i].publish(data)
            if tap is not None:
                tap.write(self.tap_ir[i], time.time_ns(), data)
        if which is not None:
            return
        c = Clock(clock=stamp)
        self.clock_pub.publish(c)
        if tap is not None:
            tap.write(self.tap_clock, time.time_ns(), serialize_message(c))

    def poll_kernels(self):
        """compiled: the kernels load in the background from the first step on (not before:
        the robots' start-up needs the CPU); the world switches to them when they are ready."""
        if self.compiled is True:
            self.compiled = kernels.BackgroundLoad(self.world)
        elif self.compiled.poll() is not None:
            self.get_logger().info('stepping with the compiled kernels' if self.compiled.ok else
                                   'compiled kernels unavailable: stepping with numpy')
            self.compiled = False

    def advance(self):
        if self.done:
            return
        cmd = self.cmd.copy()
        cmd[~self.lock.live] = 0.0        # silent robots are treated as stopped
        self.apply_obstacles()            # the engine's order: posts, repositions, step
        self.apply_teleports()
        self.world.step(cmd)
        self.sense()
        self.publish_step()
        if self.compiled is not False:
            self.poll_kernels()
        now = time.monotonic()
        self.lock.stepped(self.stamp_ns, now)
        k = self.world.step_count
        if k - self.log_step >= self.log_every:
            rtf = (k - self.log_step) * self.cfg.control_dt / max(now - self.log_wall, 1e-9)
            self.get_logger().debug(f'sim time {self.world.time:.3f} s, real-time factor {rtf:.2f}')
            self.log_wall, self.log_step = now, k
        if self.max_steps and k >= self.max_steps:
            self.done = True
            self.get_logger().info(f'max_steps {self.max_steps} reached at sim time '
                                   f'{self.world.time:.3f} s; shutting down')
            rclpy.try_shutdown(context=self.context)

    # ------------------------------------------------------------------ lockstep
    def try_advance(self):
        """Step as long as nobody active and live is still owed an answer (lockstep)."""
        if not self.done and self.lock.may_step(self.active):
            self.advance()

    def on_cmd_bytes(self, i, data):
        """Every command received (to the tap as a recorder hears it), read, then on_cmd."""
        if self.tap is not None:
            self.tap.write(self.tap_cmd[i], time.time_ns(), data)
        try:
            try:
                sec, nanosec, lin, ang = cdr.read_twist_stamped(data)
            except cdr.Unsupported:                # another encapsulation: rclpy reads it
                m = deserialize_message(data, TwistStamped)
                sec, nanosec = m.header.stamp.sec, m.header.stamp.nanosec
                lin, ang = m.twist.linear.x, m.twist.angular.z
        except Exception:  # noqa: BLE001 - bytes that are no TwistStamped: count, go on
            self.invalid_commands += 1
            self.rejections.count('malformed_cmd_vel')
            return
        self.on_cmd(i, sec * 1_000_000_000 + nanosec, lin, ang)

    def on_cmd(self, i, stamp_ns, lin, ang):
        """Robot i's command: stamp [ns], linear [m/s] and angular [rad/s] speed."""
        v = (lin, ang)
        if not (math.isfinite(v[0]) and math.isfinite(v[1])):
            self.invalid_commands += 1
            self.rejections.count('non_finite_cmd_vel')
            self.get_logger().warning(f'robot_{i}: non-finite cmd_vel ignored',
                                      throttle_duration_sec=5.0)
            return
        now = time.monotonic()
        if self.mode == 'realtime':
            self.cmd[i] = twist_to_wheels(*v, self.cfg.axle_length)
            if self.lock.realtime_command(i, now):
                self.get_logger().info(f'robot_{i} commands again')
            if not self.lock.started:       # who answered step 0
                self.lock.command(i, stamp_ns, now)
                self.maybe_start()
            return
        verdict, came_back = self.lock.command(i, stamp_ns, now)
        if verdict == FUTURE:
            self.invalid_commands += 1
            self.rejections.count('future_cmd_vel')
            self.get_logger().warning(f'robot_{i}: cmd_vel stamped in the future ignored',
                                      throttle_duration_sec=5.0)
            return
        if verdict == ACCEPTED:
            self.cmd[i] = twist_to_wheels(*v, self.cfg.axle_length)
        if came_back:
            self.get_logger().info(f'robot_{i} answers again; waiting for it again')
        if not self.lock.started:
            self.maybe_start()
            return
        self.try_advance()

    def maybe_start(self):
        """Start once every active robot answered step 0 and nothing else is awaited."""
        if not self.lock.everyone_answered(self.active):
            return
        awaited = self.awaited()
        if awaited:
            self.get_logger().info(f'every robot answered; waiting for {AWAITED[awaited[0]]}',
                                   throttle_duration_sec=2.0)
        else:
            self.start('every robot answered')

    def awaited(self):
        """What the start still waits for besides the robots, in AWAITED's order: the recorder
        (wait_for_recorder), the obstacles (wait_for_obstacles), the relative-positioning
        emulator (wait_for_relpos)."""
        out = []
        if not self.recorder_ready():
            out.append('recorder')
        if self.obstacle_requests < self.wait_for_obstacles:
            out.append('obstacles')
        if self.wait_for_relpos and self.poses_pub.get_subscription_count() < 1:
            out.append('relpos')
        return out

    def on_recorder_matched(self, msg: String):
        self.recorder_matched = set(msg.data.split())

    def recorder_ready(self):
        """With wait_for_recorder: the recorder has matched every publisher of the run's streams
        and this node's sensor publishers reach it too (IR: the robot and the recorder; joint
        states: the recorder), for one re-publication period already (the publishers' side of a
        match can lag the recorder's)."""
        if not self.wait_for_recorder:
            return True
        if not (self.recorder_needs <= self.recorder_matched and (self.tap is not None or (all(
                p.get_subscription_count() >= 2 for p in self.ir_pubs) and all(
                p.get_subscription_count() >= 1 for p in self.js_pubs)))):
            self.recorder_since = None
            return False
        now = time.monotonic()
        if self.recorder_since is None:
            self.recorder_since = now
        self.refresh_listeners()
        return now - self.recorder_since >= REPUBLISH_PERIOD

    def start(self, why):
        self.lock.started = True
        if self.wait_for_relpos:
            self.publish_poses(record=False)    # step 0's, which the emulator may not have had
        self.get_logger().info(f'starting {self.mode}: {why}')
        if self.mode == 'realtime':
            self.lock.last_cmd_wall[:] = time.monotonic()     # the wait was no silence
            self.create_timer(self.realtime_period, self.on_realtime_tick)
        else:
            self.try_advance()

    def start_anyway(self, robots):
        """startup_timeout passed: start without the robots and whatever else is missing. In
        lockstep each absence that changes the run is a break: a robot ('started_without'),
        the obstacles ('started_without_obstacles', the arena changes come late or never), the
        emulator ('started_without_relpos', its rounds miss the first steps or never come);
        the recorder changes no number (its bag is incomplete)."""
        awaited = self.awaited()
        what = [f'robots {robots}'] if robots else []
        self.get_logger().warning('startup_timeout: starting without ' + (', '.join(
            what + [AWAITED[k] for k in awaited]) or 'anyone missing'))
        if self.mode == 'lockstep':
            if robots:
                self.breaks.count('started_without', len(robots))
            for k in awaited:
                if k in CHANGES_THE_RUN:
                    self.breaks.count(f'started_without_{k}')
        self.start('startup_timeout')

    def on_watchdog(self):
        self.rejections.maybe_write()
        self.breaks.maybe_write()
        if self.done or (self.mode == 'realtime' and self.lock.started):
            return      # realtime: on_realtime_tick watches the robots once started
        t = self.lock.tick(time.monotonic(), self.active)
        if t.start_missing is not None:
            self.start_anyway(t.start_missing)
            return
        if t.republish:
            self.republish_readings()
        if t.remind:
            self.readings_resent += len(t.remind)
            self.republish_readings(t.remind)
        if t.silenced:
            if self.mode == 'lockstep':
                self.breaks.count('silenced', len(t.silenced))
            self.get_logger().warning(
                f'robots {t.silenced} silent for {self.step_timeout:g} s at sim time '
                f'{self.world.time:.3f} s: treated as stopped, no longer waited for',
                throttle_duration_sec=5.0)
            self.try_advance()

    # ------------------------------------------------------------------ realtime
    def on_realtime_tick(self):
        self.rejections.maybe_write()
        for i in self.lock.realtime_silenced(time.monotonic()):
            self.get_logger().warning(f'robot_{i}: no cmd_vel for {self.cmd_timeout:g} s; '
                                      'treated as stopped')
        self.advance()

    # ------------------------------------------------------------------ services
    def _check_id(self, i):
        return 0 <= int(i) < self.n

    def on_randomize(self, req, res):
        i = int(req.robot_id)
        if not self._check_id(i):
            res.success = False
            res.message = f'unknown robot_id {i} (robots are 0..{self.n - 1})'
            return res
        self.pending_teleports.add(i)      # applied before the next step, in robot id order
        res.success, res.message = True, 'applied before the next step'
        return res

    def apply_teleports(self):
        for i in sorted(self.pending_teleports):
            if self.world.active[i]:
                try:
                    self.world.teleport_random(i, self.teleport_rngs[i])
                except RuntimeError as e:        # arena too crowded: the robot stays
                    self.get_logger().warning(f'robot_{i}: teleport failed: {e}')
        self.pending_teleports.clear()

    def on_set_active(self, req, res):
        ids = [int(i) for i in req.robot_ids]
        bad = [i for i in ids if not self._check_id(i)]
        if bad:
            res.success = False
            res.message = f'unknown robot_ids {bad} (robots are 0..{self.n - 1}); nothing changed'
            return res
        try:
            for i in ids:
                self.world.set_active(i, bool(req.active))
        except Exception as e:  # noqa: BLE001
            res.success = False
            res.message = f'set_active failed: {e}'
            return res
        self.active = self.world.active
        self.poses = self.world.poses()
        res.success, res.message = True, ''
        if not self.lock.started:
            self.maybe_start()
        elif self.mode == 'lockstep':
            self.try_advance()
        return res


    def on_set_obstacles(self, req, res):
        """Check the posts now; land them in advance() after the step req.stamp names."""
        try:
            if not len(req.x) == len(req.y) == len(req.radius):
                raise ObstacleError('x, y and radius must have one entry per post')
            layout = check_obstacles(np.column_stack([
                np.asarray(req.x, dtype=float), np.asarray(req.y, dtype=float),
                np.asarray(req.radius, dtype=float)]), self.cfg.arena_size)
        except ObstacleError as e:
            self.rejections.count('bad_obstacles')
            self.get_logger().warning(f'set_obstacles refused: {e}')
            res.success, res.message = False, str(e)
            return res
        self.pending_obstacles.append((time_to_ns(req.stamp), layout))
        self.pending_obstacles.sort(key=lambda p: p[0])
        self.obstacle_requests += 1
        res.success = True
        res.message = f'{len(layout)} obstacle(s) after the step at {time_to_ns(req.stamp)} ns'
        return res

    def apply_obstacles(self):
        """The changes due at this step (stamped at or before it), in stamp order."""
        while self.pending_obstacles and self.pending_obstacles[0][0] <= self.stamp_ns:
            _, layout = self.pending_obstacles.pop(0)
            try:
                moved = self.world.set_obstacles(layout, self.displace_rng)
            except ObstacleError as e:           # no room for a robot it lands on
                self.rejections.count('bad_obstacles')
                self.get_logger().warning(f'set_obstacles failed: {e}')
                continue
            self.publish_obstacles(moved)
            self.get_logger().info(f'obstacles at sim time {self.world.time:.3f} s: '
                                   f'{len(layout)} post(s); robots moved out: {moved}')

    def publish_obstacles(self, moved=()):
        o = self.world.obstacles()
        m = Obstacles()
        m.header.stamp = self.stamp
        m.header.frame_id = 'arena'
        m.x, m.y, m.radius = (array.array('d', o[:, c].tobytes()) for c in range(3))
        m.displaced = array.array('H', [int(i) for i in moved])
        self.obstacles_pub.publish(m)


def main(args=None):
    run_node(ArenaSim, args, on_exit=lambda n: n.close())


if __name__ == '__main__':
    main()
