"""Listens to the swarm channel of a distributed run: evaluation records, particle bests and
learning status (and the simulator's /clock, for the sim time covered). Builds the
per-iteration history (protocol.history_row) from them; an evaluation's kind (new, best,
select, fixed) is the one its record says.

It checks everything as strictly as the robots do: the content (dpso_robot.validation), then
the sender's signature, rate and replay (dpso_robot.signing); rejected messages are counted
per reason in `rejected` and never recorded. Memory is bounded: at most `max_records` records
per robot and phase, bests and positions only for iterations 0..iterations of known particles.
`heard` says when each child was last heard working, for the rejoin watch (rejoin.py): a robot
by its status, the emulator (watch_emulator) by a new round count on /diagnostics."""
import time

import numpy as np
from diagnostic_msgs.msg import DiagnosticArray
from rclpy.node import Node
from rosgraph_msgs.msg import Clock

from dpso_interfaces.msg import EvaluationRecord, LearningStatus, ParticleBest
from dpso_common import diagnostics, qos
from dpso_robot import signing, validation
from dpso_robot.learner import assign_particles

from . import protocol
from .rejoin import EMULATOR
from .sim_time import SimTime

KIND_NAME = {EvaluationRecord.KIND_NEW: 'new', EvaluationRecord.KIND_BEST: 'best',
             EvaluationRecord.KIND_SELECT: 'select', EvaluationRecord.KIND_FIXED: 'fixed'}


class SwarmMonitor(Node):
    def __init__(self, robots, particles, phase='learn', iterations=None, key_dir='',
                 run_nonce='', max_records=None, watch_emulator=False):
        super().__init__('dpso_monitor')
        _, self.verifier = signing.load_team(key_dir, run_nonce)
        self.max_records = max_records    # per robot and phase (None: no limit)
        self.records_of = {}              # (phase, robot) -> records kept
        self.robots = robots
        self.particles = particles
        self.iterations = iterations   # bests claiming a later iteration are rejected
        self.owner_of = {p: r for r, ps in enumerate(assign_particles(robots, particles))
                         for p in ps}
        self.rejected = {}             # reason -> count of particle bests not recorded
        self.phase = phase
        self.evaluations = []          # dicts, in arrival order
        self.bests = {}                # iteration -> {particle: (performance, count, position)}
        self.positions = {}            # iteration -> {particle: position evaluated as 'new'}
        self.status = {}               # robot -> LearningStatus
        self.heard = {}                # child name -> wall time (monotonic s) last heard working
        self.emulator_rounds = None    # the emulator's round count in its latest diagnostics
        self.callbacks = 0             # messages handled (lets the caller drain its queue)
        self.senders = {}              # robot -> set of robots whose bests it could have heard
        self.sim_time = SimTime()      # sim s each phase covered, over simulator restarts
        self.create_subscription(EvaluationRecord, '/swarm/evaluations', self.on_eval,
                                 qos.EVALUATIONS_SUB)
        self.create_subscription(ParticleBest, '/swarm/particle_best', self.on_best, qos.SWARM_SUB)
        for r in range(robots):
            self.create_subscription(LearningStatus, f'/robot_{r}/learning_status',
                                     self.on_status, qos.STATUS_SUB)
        # the simulator's clock (every clock_every steps; none on real robots) says how far
        # sim time went between the robots' statuses: a simulator killed between two of them
        # still has its whole time counted (statuses come every 256 readings in lockstep)
        self.create_subscription(Clock, '/clock', self.on_clock, qos.CLOCK_SUB)
        if watch_emulator:       # whether a restarted emulator rejoined (rejoin.py)
            self.create_subscription(DiagnosticArray, '/diagnostics', self.on_diagnostics, 10)
        diagnostics.publish_periodically(self, lambda: [diagnostics.status(
            'dpso_monitor', 'monitor', self.rejected, 0, dict(
                phase=self.phase, evaluations=len(self.evaluations),
                done_robots=self.done_robots()))])

    def reset(self, robots, phase, max_records=None):
        self.robots, self.phase = robots, phase
        self.status = {}
        self.max_records = max_records

    def _reject(self, bad, what):
        self.rejected[bad] = self.rejected.get(bad, 0) + 1
        self.get_logger().warn(f'{what} not recorded ({bad}): {self.rejected}',
                               throttle_duration_sec=5.0)

    @property
    def sim_seconds(self):
        return float(sum(self.phase_sim.values()))

    @property
    def phase_sim(self):
        """{phase: sim s covered}."""
        return self.sim_time.by_phase()

    @property
    def last_stamp(self):
        """[s] the sim time of the last stamped message (0 after a simulator restart)."""
        return self.sim_time.last

    def simulator_restarted(self):
        """The simulator died and starts again at sim time 0: a new time base."""
        self.sim_time.new_time_base(self.phase)

    def _stamp(self, h):
        t = h.stamp.sec + h.stamp.nanosec * 1e-9
        self.sim_time.stamp(self.phase, t)
        return t

    def on_clock(self, m):
        """Sim time only: not a message from the swarm (callbacks, heard are the robots')."""
        self.sim_time.stamp(self.phase, m.clock.sec + m.clock.nanosec * 1e-9)

    def on_eval(self, m):
        self.callbacks += 1
        learning = self.phase == 'learn'
        key = (self.phase, m.robot_id)
        bad = validation.check_evaluation_record(
            m.robot_id, m.particle_id, m.iteration, m.kind, m.performance, m.weights,
            self.owner_of, self.robots, learning, self.iterations if learning else None) or \
            self.verifier.check(m)
        if bad is None and self.max_records is not None and \
                self.records_of.get(key, 0) >= self.max_records:
            bad = 'too_many_records'
        if bad:
            return self._reject(bad, 'evaluation record')
        self.verifier.commit(m)
        self.records_of[key] = self.records_of.get(key, 0) + 1
        kind = KIND_NAME[m.kind]        # validated above
        rec = dict(phase=self.phase, robot=m.robot_id,
                   particle=-1 if m.particle_id == 65535 else m.particle_id,
                   iteration=m.iteration, kind=kind, performance=m.performance,
                   sim_time=self._stamp(m.header), weights=list(m.weights))
        self.evaluations.append(rec)
        if kind == 'new':
            self.positions.setdefault(m.iteration, {})[m.particle_id] = np.array(m.weights)

    def on_best(self, m):
        self.callbacks += 1
        # the robots' own rule (validation.py), the iteration window being the planned run
        bad = validation.check_particle_best(
            m.robot_id, m.particle_id, m.iteration, m.position, m.performance, m.evaluations,
            self.owner_of, m.iteration, self.particles, self.robots)
        if bad is None and self.iterations is not None and m.iteration > self.iterations:
            bad = 'iteration_out_of_window'
        bad = bad or self.verifier.check(m)
        if bad:
            return self._reject(bad, 'particle best')
        self.verifier.commit(m)
        self.bests.setdefault(m.iteration, {})[m.particle_id] = (
            m.performance, m.evaluations, np.array(m.position))

    def on_status(self, m):
        self.callbacks += 1
        bad = validation.check_status(
            m.robot_id, m.phase, m.neighbours, (m.elapsed, m.current_performance,
                                                m.best_performance), self.robots,
            self.particles) or self.verifier.check(m)
        if bad:
            return self._reject(bad, 'learning status')
        self.verifier.commit(m)
        self._stamp(m.header)
        self.status[m.robot_id] = m
        self.heard[f'robot_{m.robot_id}'] = time.monotonic()

    def on_diagnostics(self, m):
        """The emulator is heard working when it reports a round count > 0 other than its
        last one: it hears the true poses (a restarted one counts from 0 again)."""
        for st in m.status:
            if st.name != EMULATOR:
                continue
            rounds = next((kv.value for kv in st.values if kv.key == 'rounds'), None)
            try:
                rounds = int(rounds)
            except (TypeError, ValueError):
                continue
            if rounds > 0 and rounds != self.emulator_rounds:
                self.heard[EMULATOR] = time.monotonic()
            self.emulator_rounds = rounds

    def done_robots(self):
        return sum(1 for s in self.status.values() if s.phase == LearningStatus.PHASE_DONE)

    def count(self, phase, kind=None):
        return sum(1 for e in self.evaluations
                   if e['phase'] == phase and (kind is None or e['kind'] == kind))

    def history(self, diversity=True):
        """protocol.history_row of every complete iteration: every particle's best of it is
        known, or (its robot realigned with the swarm and skipped it) the one it kept through
        it, its latest before and one after (diversity None while some position evaluated in
        it is missing, or without diversity: the progress line needs none, and the first one
        imports scipy: 0.7 s of CPU that the lockstep would share)."""
        out = []
        for it in sorted(self.bests):
            b = dict(self.bests[it])
            for p in set(range(self.particles)) - set(b):
                kept = self._kept_through(p, it)
                if kept is not None:
                    b[p] = kept
            if len(b) < self.particles:
                continue
            pos = self.positions.get(it, {})
            out.append(protocol.history_row(
                it, [b[p][0] for p in sorted(b)],
                [pos[p] for p in sorted(pos)] if diversity and len(pos) == self.particles
                else None))
        return out

    def _kept_through(self, p, it):
        """Particle p's best at its latest iteration before `it`, when one after `it` is known
        too (its robot skipped `it`); else None."""
        before = [k for k in self.bests if k < it and p in self.bests[k]]
        if not before or not any(k > it and p in self.bests[k] for k in self.bests):
            return None
        return self.bests[max(before)][p]

    def final_best(self):
        """(performance, particle, position) of the best personal best of the last iteration."""
        hist = [it for it in sorted(self.bests) if len(self.bests[it]) >= self.particles]
        if not hist:
            return None
        b = self.bests[hist[-1]]
        pid = max(b, key=lambda k: (b[k][0], -k))
        return b[pid][0], pid, b[pid][2]
