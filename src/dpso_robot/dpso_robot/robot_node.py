"""The robot node: one robot of the distributed PSO swarm, one OS process.

Thin glue around the pure modules: readings in -> SwarmStepper (n = 1) -> wheel command out;
agent events -> particle bests broadcast, evaluation records, checkpoints. What it sends on the
swarm channel it signs, what it hears it verifies (signing.py, docs/SECURITY.md); its logs are
written off the control path (background.py); its health goes to /diagnostics. It talks only to a
driver's topics (ir_proximity, cmd_vel and, for Models A and B, relative_positions) and to the
swarm channel, so the simulator and real Khepera III drivers are interchangeable
(docs/DRIVER.md). It subscribes to nothing it does not use: the score comes from the commanded
speeds, so wheel encoders (joint_states) are for odometry and bags, not for this node.
The step's two messages travel as bytes: the reading is read from its CDR bytes
(dpso_common.cdr) and the command patched into a template (dpso_common.cdr_patch), not built as
Python messages.
"""
import os
import struct
import time

import numpy as np
from builtin_interfaces.msg import Time
from geometry_msgs.msg import TwistStamped
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rclpy.serialization import deserialize_message

from dpso_interfaces.msg import (EvaluationRecord, IrProximity, LearningStatus, ParticleBest,
                                 RelativePositions)
from dpso_interfaces.srv import RandomizePose

from dpso_common import cdr, diagnostics, diff_drive, qos, seeds
from dpso_common.background import BackgroundWriter, CsvLog, LatestWrite
from dpso_common.cdr_patch import Patcher
from dpso_common.config import ConfigError
from dpso_common.params import declare
from dpso_common.rejections import LockstepLog, RejectionLog
from dpso_common.spin import run_node

from . import relpos_rounds, signing, validation
from .agent import Agent, AgentConfig, FixedSchedule
from .learner import BestRecord, RobotLearner, assign_particles
from .pso import PsoParams
from .relpos_buffer import RangeBuffer
from .spec import SPEC, check
from .stamps import FUTURE, OLD, REPEAT, STAND_STILL, StampGuard, in_future
from .state import load_latest_good, save_snapshot, snapshot
from .stepper import SwarmStepper

KIND_CODE = {'new': EvaluationRecord.KIND_NEW, 'best': EvaluationRecord.KIND_BEST,
             'select': EvaluationRecord.KIND_SELECT, 'fixed': EvaluationRecord.KIND_FIXED}
PHASE = {'evaluate': LearningStatus.PHASE_EVALUATING, 'shuffle': LearningStatus.PHASE_SHUFFLING,
         'done': LearningStatus.PHASE_DONE}
NO_PARTICLE = validation.NO_PARTICLE
_F64 = struct.Struct('<d')
REJECTIONS_WRITE_PERIOD = 1.0   # wall s: rejection counts are written at most this often
RELPOS_KEPT = 32                # relative-position measurements buffered by stamp


class RobotNode(Node):
    def __init__(self):
        super().__init__('dpso_robot')
        p = self.p = declare(self, SPEC)
        try:
            check(p)
        except ConfigError as e:
            self.get_logger().fatal(f'bad parameter: {e}')
            raise SystemExit(2)
        self.rid = int(p['robot_id'])
        # the particles each robot manages (learning only; a test evaluates one fixed controller)
        self.assignment = (assign_particles(int(p['robots']), int(p['particles']))
                           if p['task'] == 'learn' else [[] for _ in range(int(p['robots']))])
        self.owner_of = {pid: r for r, pids in enumerate(self.assignment) for pid in pids}
        self.writer = BackgroundWriter()     # file writes off the control path
        self._ckpt_writes = LatestWrite(self.writer, self._write_checkpoint)
        self.rejections = RejectionLog(
            os.path.join(p['state_dir'], f'rejections_robot_{self.rid}.json')
            if p['state_dir'] else None, REJECTIONS_WRITE_PERIOD, self.writer, robot_id=self.rid)
        # lockstep: a segment end that went on without what it waits for (after lockstep_wait)
        self.breaks = LockstepLog(
            os.path.join(p['state_dir'], f'lockstep_robot_{self.rid}.json')
            if p['state_dir'] else None, REJECTIONS_WRITE_PERIOD, self.writer, robot_id=self.rid)
        for log in (self.rejections, self.breaks):
            if log.load_error:
                self.get_logger().error(f'counts restart: {log.load_error}')
        self.rejected = self.rejections.counts
        try:
            self.signer, self.verifier = signing.load_team(p['key_dir'], p['run_nonce'],
                                                           self.rid)
        except (OSError, ValueError) as e:     # PermissionError: a key others may read
            self.get_logger().fatal(f'cannot load the keys in key_dir {p["key_dir"]!r}: {e}')
            raise SystemExit(2)
        if self.signer is None:
            self.get_logger().warn('no key_dir: messages go out unsigned and no particle best '
                                   'is accepted (docs/SECURITY.md)')
        self.checkpoint_errors = 0
        self.neighbours = []
        self._ckpt = None
        cfg = AgentConfig(iterations=int(p['iterations']), eval_seconds=float(p['eval_seconds']),
                          shuffle_seconds=float(p['shuffle_seconds']), shuffle=p['shuffle'],
                          final_select_repeats=int(p['final_select_repeats']),
                          max_speed=float(p['max_speed']),
                          realign_iterations=int(p['realign_iterations']))
        self.cfg = cfg
        if p['task'] == 'test':
            seed = seeds.final_test_seed(p['seed'], p['final_test'])   # checked by the spec
            self.schedule = FixedSchedule(np.array(p['test_weights'], dtype=float),
                                          int(p['final_test_repeats']), cfg,
                                          seeds.shuffle_rng(seed, self.rid))
            self.learner = None
        else:
            self.schedule = self._make_agent(cfg)
            self.learner = self.schedule.learner
        self.stepper = SwarmStepper([self.schedule], float(p['control_dt']), cfg.max_speed)
        self._open_logs()

        ns = self.get_namespace().rstrip('/')
        self.frame = (ns.lstrip('/') or f'robot_{self.rid}') + '/base_link'
        self.cmd_pub = self.create_publisher(TwistStamped, 'cmd_vel', 10)
        cmd = TwistStamped()
        cmd.header.frame_id = self.frame
        self.cmd_patch = Patcher(cmd, [('twist.linear.x', 'd'), ('twist.angular.z', 'd')])
        self.status_pub = self.create_publisher(LearningStatus, 'learning_status', qos.STATUS)
        self.best_pub = self.create_publisher(ParticleBest, '/swarm/particle_best', qos.SWARM)
        self.eval_pub = self.create_publisher(EvaluationRecord, '/swarm/evaluations', qos.EVALUATIONS)
        self.create_subscription(ParticleBest, '/swarm/particle_best', self.on_best,
                                 qos.SWARM_SUB)
        self.create_subscription(IrProximity, 'ir_proximity', self.on_ir_bytes, qos.SENSOR_SUB,
                                 raw=True)
        if p['neighborhood'] in ('model_a', 'model_b'):     # lbest never uses ranges
            self.create_subscription(RelativePositions, 'relative_positions', self.on_relpos,
                                     qos.SENSOR_SUB)
        self.reposition = self.create_client(RandomizePose, '/arena_sim/randomize_pose',
                                             qos_profile=qos.services(p['robots']))
        self.relpos = RangeBuffer(RELPOS_KEPT, float(p['relpos_max_age']))
        self._deferred = None            # (reading, wall time) of a reading held back
        self._repositioning = None       # (reading, future or None): answered once moved
        if float(p['lockstep_wait']) > 0:
            self.create_timer(0.1, self._check_wait,     # lockstep_wait is seconds: 0.1 s will do
                              clock=Clock(clock_type=ClockType.STEADY_TIME))
        self.stamps = StampGuard(float(p['control_dt']), float(p['start_time']),
                                 max_gap=float(p['max_reading_gap']),
                                 future_tolerance=float(p['future_tolerance']))
        self.last_cmd = (0.0, 0.0)
        self.readings = 0
        self.standing = 0                # readings before start_time (stood still)
        self.time_base_resets = 0
        self.gaps_bridged = 0            # short gaps in the readings, the evaluation went on
        self.gaps_restarted = 0          # longer ones: the evaluation restarted
        self.realignments = 0            # times this robot skipped to the swarm's iteration
        self.relpos_stale = 0            # segment ends whose relative positions were stale
        diagnostics.publish_periodically(self, self._diagnostics)
        self.create_timer(REJECTIONS_WRITE_PERIOD, self._maybe_write_counts,
                          clock=Clock(clock_type=ClockType.STEADY_TIME))   # wall time
        self.get_logger().info(
            f'robot {self.rid}: task={p["task"]} particles={self.assignment[self.rid]} '
            f'neighborhood={p["neighborhood"]} iteration={getattr(self.learner, "iteration", 0)}')

    # --- set-up ---------------------------------------------------------------
    def _make_agent(self, cfg):
        p = self.p
        params = PsoParams(particles=int(p['particles']))
        agent = Agent(RobotLearner(self.rid, self.assignment[self.rid], params, p['neighborhood'],
                                   float(p['radius']), seeds.learner_rng(p['seed'], self.rid)),
                      cfg, seeds.shuffle_rng(p['seed'], self.rid))
        if p['state_dir']:
            self._ckpt = os.path.join(p['state_dir'], f'robot_{self.rid}.json')
            state, problems = load_latest_good(self._ckpt)
            corrupt = [m for m in problems if not m.endswith(': missing')]
            for msg in corrupt:
                self.get_logger().error(f'checkpoint rejected: {msg}')
            if state is not None and corrupt:
                self.get_logger().error('falling back to the previous good checkpoint '
                                        f'{self._ckpt}.prev')
            elif state is None and corrupt:
                self.get_logger().error('no good checkpoint left: learning starts again from '
                                        'iteration 0')
            if state is not None:
                agent.learner = RobotLearner.from_dict(state['learner'],
                                                       seeds.learner_rng(p['seed'], self.rid))
                agent.restore(state)
                self.get_logger().info(f'resumed from checkpoint at iteration '
                                       f'{agent.learner.iteration} ({agent.stage})')
        return agent

    def _open_logs(self):
        self.csv = None
        if self.p['state_dir']:
            os.makedirs(self.p['state_dir'], exist_ok=True)
            self.csv = CsvLog(os.path.join(self.p['state_dir'],
                                           f'evaluations_robot_{self.rid}.csv'),
                              ['robot', 'mode', 'iteration', 'particle', 'kind', 'performance'],
                              self.writer)

    def _maybe_write_counts(self):
        self.rejections.maybe_write()
        self.breaks.maybe_write()

    def write_rejections(self, force=False):
        """state_dir/rejections_robot_<id>.json: {"robot_id", "rejected": {reason: count},
        "total"}, atomically; at each checkpoint, at most every REJECTIONS_WRITE_PERIOD wall
        seconds while new rejections arrive, and on shutdown."""
        self.rejections.write(force)

    def close(self):
        """Last writes on shutdown."""
        if self.csv is not None:
            self.csv.close()
        self.rejections.close()
        self.breaks.close()
        self.writer.close()

    def _diagnostics(self):
        w = self.writer
        errors = w.errors + self.rejections.write_errors + self.checkpoint_errors
        if errors:
            last = w.last_error or self.rejections.last_write_error
            self.get_logger().error(f'{errors} file writes failed (last: {last})',
                                    throttle_duration_sec=10.0)
        return [diagnostics.status(f'dpso_robot: robot_{self.rid}', f'robot_{self.rid}',
                                   self.rejected, errors, dict(
                                       iteration=getattr(self.learner, 'iteration', 0),
                                       readings=self.readings, signed=self.signer is not None,
                                       time_base_resets=self.time_base_resets,
                                       gaps_bridged=self.gaps_bridged,
                                       gaps_restarted=self.gaps_restarted,
                                       realignments=self.realignments,
                                       relpos_stale=self.relpos_stale,
                                       lockstep_wait_timeouts=self.breaks.total,
                                       writes_dropped=w.dropped))]

    # --- inputs ----------------------------------------------------------------
    def _reject(self, reason):
        self.rejections.count(reason)
        self.get_logger().warn(f'rejected input ({reason}); counts so far: {self.rejected}',
                               throttle_duration_sec=5.0)

    def _now(self):
        """This node's clock [ns] (sim time with use_sim_time; 0 before the first /clock)."""
        return self.get_clock().now().nanoseconds

    def _future(self, stamp, reason):
        """Reject (count, log) an input stamped more than future_tolerance ahead of our clock."""
        now = self._now()
        if not in_future(stamp, now, float(self.p['future_tolerance'])):
            return False
        self._reject(reason)
        self.get_logger().warn(f'{reason}: stamped {(stamp - now) * 1e-9:.3f} s ahead of this '
                               f'node\'s clock (future_tolerance {self.p["future_tolerance"]} s)',
                               throttle_duration_sec=5.0)
        return True

    def on_relpos(self, msg):
        bad = validation.check_relative_positions(msg.ids, msg.ranges, msg.bearings,
                                                  int(self.p['robots']))
        if bad:
            return self._reject(bad)
        stamp = msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec
        if self._future(stamp, 'relpos_future_stamp'):
            return
        # a measurement older than the newest kept is a new time base: the buffer restarts
        self.relpos.add(stamp, {int(i): float(r) for i, r in zip(msg.ids, msg.ranges)})
        self._release()

    def _ranges_at(self, stamp):
        """The latest relative positions measured at or before `stamp` [ns] (None: none)."""
        return self.relpos.latest_at(stamp)

    def _must_wait(self, stamp):
        """Lockstep: what the reading at `stamp` waits for, if it ends a segment that needs
        relative positions or particle bests that have not arrived yet ('' where none)."""
        st = self.stepper
        if float(self.p['lockstep_wait']) <= 0 or self.learner is None or st.reading == 0 \
                or st.readings_to_next_end > 1:
            return ''
        if self.p['neighborhood'] != 'lbest':
            dt = float(self.p['control_dt'])
            k = int(round(stamp * 1e-9 / dt))
            rate = float(self.p['relpos_rate'])
            due = relpos_rounds.first_step_of_round(relpos_rounds.round_at_step(k, dt, rate),
                                                    dt, rate) * int(round(dt * 1e9))
            got = self._ranges_at(stamp)
            if got is None or got[0] < due:
                return (f'the relative positions of sim time {due * 1e-9:.3f} s (latest: '
                        f'{"none" if got is None else f"{got[0] * 1e-9:.3f} s"})')
        seg, lr = st.segments[0], self.learner
        if seg.kind == 'shuffle' and seg.exchange and lr.phase == 'move' and \
                lr.iteration < self.cfg.iterations:
            missing = []
            for pid in range(int(self.p['particles'])):
                if pid not in lr.particles:
                    kb = lr.known_bests.get(pid)
                    if kb is None or kb.iteration < lr.iteration:
                        missing.append(pid)
            if missing:
                return f'the iteration {lr.iteration} bests of particles {missing}'
        return ''

    def _release(self, force=False):
        """Go on with a held-back reading once what it waits for is there (or on timeout)."""
        if self._deferred is None:
            return
        reading, _ = self._deferred
        missing = self._must_wait(reading[0])
        if missing and not force:
            return
        self._deferred = None
        if force and missing:
            self.breaks.count('wait_timed_out')
            self.get_logger().warn(f'waited {self.p["lockstep_wait"]} s for {missing}; going '
                                   'on without them (the lockstep breaks)',
                                   throttle_duration_sec=5.0)
        self._step(reading)

    def _check_wait(self):
        if self._deferred is not None and \
                time.monotonic() - self._deferred[1] > float(self.p['lockstep_wait']):
            self._release(force=True)

    def on_best(self, msg):
        if self.learner is None or msg.robot_id == self.rid:
            return
        # what it says (validation.py, cheap), then who sent it (signature, rate, replay:
        # signing.py): garbage costs no signature verification
        stamp = msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec
        bad = validation.check_particle_best(
            msg.robot_id, msg.particle_id, msg.iteration, msg.position, msg.performance,
            msg.evaluations, self.owner_of, self.learner.iteration, int(self.p['particles']),
            int(self.p['robots']))
        if bad == 'iteration_out_of_window' and \
                self.learner.iteration < msg.iteration <= int(self.p['iterations']) and \
                self.verifier.check(msg) is None:
            # too far ahead to enter our swarm's state (the window's check is the last), but
            # an authentic sign that we fell behind: it counts towards realigning (a replay of
            # it says no more than the sender's real progress)
            self.schedule.note_progress(msg.robot_id, msg.iteration, self._trusted(stamp))
        bad = bad or self.verifier.check(msg)
        if bad:
            return self._reject(bad)
        self.verifier.commit(msg)
        self.schedule.hear(BestRecord(msg.particle_id, msg.robot_id, msg.iteration,
                                      np.array(msg.position, dtype=float), msg.performance,
                                      msg.evaluations), self._trusted(stamp))
        self._release()

    def _trusted(self, stamp):
        """A best's stamp for realigning. A best is judged by its iteration, not its stamp:
        one from a robot still on an older time base (the simulator restarted) is as good, so
        it is kept, and its stamp, when further ahead of our clock than future_tolerance,
        counts as now."""
        now = self._now()
        return now if in_future(stamp, now, float(self.p['future_tolerance'])) else stamp

    def on_ir_bytes(self, data):
        """A reading as its CDR bytes: read (other encapsulations through rclpy), then on_ir."""
        try:
            try:
                sec, nanosec, proximity = cdr.read_ir_proximity(data)
            except cdr.Unsupported:
                m = deserialize_message(data, IrProximity)
                sec, nanosec, proximity = m.header.stamp.sec, m.header.stamp.nanosec, \
                    [float(x) for x in m.proximity]
        except Exception:  # noqa: BLE001 - bytes that are no IrProximity: count, go on
            return self._reject('ir_malformed')
        self.on_ir(sec, nanosec, proximity)

    def on_ir(self, sec, nanosec, proximity):
        """One reading: its stamp (sec, nanosec) and its 9 normalised values."""
        bad = validation.check_ir(proximity)
        if bad:
            return self._reject(bad)
        stamp = sec * 1_000_000_000 + nanosec
        reading = (stamp, sec, nanosec, proximity)
        if self._deferred is not None:
            if stamp == self._deferred[0][0]:
                return                  # repeated while held back: the answer is still to come
            self._release(force=True)   # a newer reading came: go on without what was missing
        if self._repositioning is not None:
            if stamp == self._repositioning[0][0]:
                return self._ask_reposition()   # repeated while we wait to be moved
            self._gave_up_reposition()  # a newer reading: the world went on without it
        v = self.stamps.check(stamp, self._now())
        if v.action == REPEAT:                      # the driver repeated a reading: answer again
            return self._publish_cmd(reading, self.last_cmd)
        if v.action == OLD:
            return self._reject('ir_old_stamp')
        if v.action == FUTURE:
            self._reject('ir_future_stamp')
            return self.get_logger().warn(
                f'IR reading stamped {v.seconds:.3f} s ahead of this node\'s clock '
                f'(future_tolerance {self.p["future_tolerance"]} s): rejected',
                throttle_duration_sec=5.0)
        if v.restart == 'time_base':
            self.get_logger().warn(
                f'sensor time went back {v.seconds:.3f} s: a new time base (driver or simulator '
                'restarted); the evaluation in progress is discarded and restarted')
            self.time_base_resets += 1
            self.stepper.restart_segment(0)
            if self.learner is not None:
                self.schedule.new_time_base()
        elif v.restart == 'gap':
            self.gaps_restarted += 1
            self.get_logger().warn(f'sensor data missing for {v.seconds:.2f} s (more than '
                                   f'max_reading_gap {self.p["max_reading_gap"]} s): the '
                                   'evaluation in progress is discarded and restarted')
            self.stepper.restart_segment(0)
        elif v.bridged:
            self.gaps_bridged += 1
            self.get_logger().info(f'sensor data missing for {v.seconds:.2f} s: gap bridged '
                                   f'({v.bridged} readings unscored, {self.gaps_bridged} so far)',
                                   throttle_duration_sec=5.0)
            self.stepper.skip_readings(0, v.bridged)
        if v.action == STAND_STILL:                 # not started yet: still, and seen
            self._publish_cmd(reading, (0.0, 0.0))
            self.standing += 1
            if self.standing % int(self.p['status_every']) == 0:
                self._publish_status(Time(sec=sec, nanosec=nanosec), waiting=True)
            return
        if self._must_wait(stamp):
            self._deferred = (reading, time.monotonic())
            return
        self._step(reading)

    def _step(self, reading):
        stamp, sec, nanosec, proximity = reading
        st = self.stepper
        if self.learner is not None and st.reading > 0 and st.readings_to_next_end <= 1 and \
                self.p['neighborhood'] != 'lbest':
            self._set_ranges(stamp)         # a segment ends: the measurement in force now
        cmd, events, repositions = st.on_readings(np.array(proximity, dtype=float)[None])
        self.readings += 1
        if self.learner is not None and self.schedule.realign_due():
            seg, more = self.schedule.realign(stamp)
            cmd = st.replace_segment(0, seg)[None]
            events = list(events) + [(0, e) for e in more]
            repositions = [0] if seg.reposition else []
        stamp_msg = Time(sec=sec, nanosec=nanosec) if events or \
            self.readings % int(self.p['status_every']) == 0 else None
        for _, ev in events:
            self._handle(ev, stamp_msg)
        self.last_cmd = (float(cmd[0, 0]), float(cmd[0, 1]))
        if repositions:
            # answer this step only once the simulator has moved us, so the run is repeatable
            self._repositioning = (reading, None)
            self._ask_reposition()
        else:
            self._publish_cmd(reading, self.last_cmd)
        if stamp_msg is not None:
            self._publish_status(stamp_msg)

    def _ask_reposition(self):
        """Ask the simulator to move us to a random place before the step that answers the
        reading held in _repositioning; the answer goes out with the response. The lockstep
        simulator repeats the reading every 0.5 s while it waits for the answer: at each
        repeat a simulator whose service this node has not discovered yet (start-up with many
        processes) is asked, and one whose response has not come is asked again (a response
        can be lost when dozens of robots shuffle at once; the simulator moves a robot once
        per step however often it is asked)."""
        reading, fut = self._repositioning
        if not self.reposition.service_is_ready():
            self.get_logger().warn('/arena_sim/randomize_pose is not available (yet): the step '
                                   'is answered once the simulator has moved this robot',
                                   throttle_duration_sec=5.0)
            return
        if fut is not None:
            self.reposition.remove_pending_request(fut)
        fut = self.reposition.call_async(RandomizePose.Request(robot_id=self.rid))
        self._repositioning = (reading, fut)
        fut.add_done_callback(lambda f, r=reading: self._repositioned(r, f))

    def _repositioned(self, reading, fut):
        if self._repositioning is not None and self._repositioning[1] is fut:
            self._repositioning = None
            self._publish_cmd(reading, self.last_cmd)

    def _gave_up_reposition(self):
        """A newer reading came while we waited to be moved (real time, or a simulator that
        stopped waiting for us): go on where we are."""
        reading, fut = self._repositioning
        if fut is None:
            self.get_logger().warn('went on without the random reposition of this shuffle '
                                   '(/arena_sim/randomize_pose not available)',
                                   throttle_duration_sec=5.0)
        else:
            self.reposition.remove_pending_request(fut)
        self._repositioning = None

    def _set_ranges(self, stamp):
        ranges, age = self.relpos.in_force(stamp)
        if ranges is None and age is not None:
            self.relpos_stale += 1
            self.get_logger().warn(f'relative positions {age:.2f} s old at the end of a segment '
                                   f'(relpos_max_age {self.p["relpos_max_age"]} s): stale, no '
                                   'neighbours', throttle_duration_sec=5.0)
        self.schedule.set_ranges(ranges or {})     # none yet, or stale: no neighbours

    # --- outputs ----------------------------------------------------------------
    def _publish_cmd(self, reading, wheels):
        """The command answering `reading` (stamped as it is): wheel speeds [m/s] as a twist."""
        lin, ang = diff_drive.wheels_to_twist(wheels[0], wheels[1], float(self.p['axle_length']))
        self.cmd_pub.publish(self.cmd_patch.patch(reading[1], reading[2], _F64.pack(lin),
                                                  _F64.pack(ang)))

    def _handle(self, ev, stamp):
        if ev.kind == 'broadcast':
            for r in ev.data['records']:
                self.best_pub.publish(self._signed(self._best_msg(r, stamp)))
        elif ev.kind == 'evaluated':
            d = ev.data
            m = EvaluationRecord(robot_id=self.rid, iteration=int(d['iteration']),
                                 kind=KIND_CODE[d['kind']], performance=float(d['score']),
                                 duration=float(self.cfg.eval_seconds),
                                 steps=int(d['steps']),
                                 weights=[float(w) for w in d['weights']])
            m.particle_id = NO_PARTICLE if d['particle_id'] < 0 else int(d['particle_id'])
            m.header.stamp = stamp
            self.eval_pub.publish(self._signed(m))
            if self.csv is not None:
                self.csv.write([self.rid, self.p['task'], d['iteration'], d['particle_id'],
                                d['kind'], repr(float(d['score']))])
        elif ev.kind == 'moved':
            self.neighbours = sorted({n for ids in ev.data['neighborhoods'].values() for n in ids})
        elif ev.kind == 'checkpoint' and self._ckpt:
            self._checkpoint()
        elif ev.kind == 'selected':
            self.get_logger().info(f'final selection means: {ev.data["means"]}')
        elif ev.kind == 'realigned':
            self.realignments += 1
            d = ev.data
            self.get_logger().warn(
                f'fell behind the swarm: realigned from iteration {d["from"]} to the exchange '
                f'window of iteration {d["to"]} ({d["elapsed"]:.2f} s into it); iterations '
                f'{d["not_evaluated"]} not evaluated')

    def _checkpoint(self):
        """The state as of now; its file is written on the background writer (checksum, file and
        fsyncs: milliseconds that in lockstep would hold every robot), the newest state only
        where checkpoints come faster than the disk, and close() waits for it."""
        try:
            canon = snapshot(self.schedule.to_dict())
        except ValueError as e:             # a NaN would have been written
            self._checkpoint_failed(e)
        else:
            self._ckpt_writes.submit(canon)    # a newer one replaces one still waiting
        self.write_rejections(force=True)

    def _write_checkpoint(self, canon):
        try:
            save_snapshot(self._ckpt, canon)
        except OSError as e:
            self._checkpoint_failed(e)

    def _checkpoint_failed(self, e):
        self.checkpoint_errors += 1
        self.get_logger().error(f'checkpoint not written, the previous one is kept: {e}')

    def _signed(self, m):
        return m if self.signer is None else self.signer.sign(m)

    def _best_msg(self, r, stamp):
        m = ParticleBest(robot_id=self.rid, particle_id=int(r.particle_id),
                         iteration=int(r.iteration), position=[float(x) for x in r.position],
                         performance=float(r.performance), evaluations=int(r.count))
        m.header.stamp = stamp
        return m

    def _publish_status(self, stamp, waiting=False):
        """waiting: before start_time (PHASE_WAITING; the orchestrator sees it alive)."""
        seg = self.stepper.segments[0]      # None before the start
        m = LearningStatus(robot_id=self.rid, iterations_total=int(self.p['iterations']))
        m.header.stamp = stamp
        if waiting or seg is None:
            m.phase, m.particle_id = LearningStatus.PHASE_WAITING, NO_PARTICLE
        else:
            m.phase = PHASE[seg.kind]
            if seg.kind == 'shuffle' and seg.exchange:
                m.phase = LearningStatus.PHASE_EXCHANGING
            if seg.kind == 'evaluate' and seg.eval_kind in ('select', 'fixed'):
                m.phase = (LearningStatus.PHASE_SELECTING if seg.eval_kind == 'select'
                           else LearningStatus.PHASE_TESTING)
            m.particle_id = NO_PARTICLE if seg.particle_id < 0 else int(seg.particle_id)
            m.evaluation_kind = KIND_CODE.get(seg.eval_kind, 2)
        m.elapsed = float(self.stepper.count[0] * float(self.p['control_dt']))
        m.current_performance = 0.0 if seg is None else self.stepper.current_performance(0)
        if self.learner is not None:
            m.iteration = int(self.learner.iteration)
            best = self.learner.best_record()
            if best is not None:
                m.best_performance = float(best.performance)
                m.best_evaluations = int(best.count)
        m.neighbours = [int(n) for n in self.neighbours]
        m.rejected_messages = self.rejections.total
        self.status_pub.publish(self._signed(m))


def main(args=None):
    run_node(RobotNode, args, on_exit=lambda n: n.close())


if __name__ == '__main__':
    main()
