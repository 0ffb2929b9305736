"""The phases of a distributed run: learning, then the end protocol (Sec. 3.1): selection of
the best candidate (5 runs each), 40 runs of it alone, 40 runs with the whole team running it.
What is evaluated, the selection rule, the tests' seeds and the result are protocol.py's (the
headless engine's too)."""
import csv
import gc
import json
import os
import shutil
import signal
import time

import rclpy
from rclpy.executors import ExternalShutdownException
from rclpy.signals import SignalHandlerOptions
from ament_index_python.packages import get_package_prefix
from tqdm import tqdm

from dpso_common import seeds
from dpso_common.khepera import CONTROL_DT
from dpso_robot import spec as robot_spec
from dpso_robot.agent import selection_means
from dpso_robot.signing import provision_run
from dpso_common.spin import make_executor

from . import pose_log, protocol, trajectories
from .monitor import SwarmMonitor
from .plots import plot_history
from .processes import ProcessGroup


def executable(pkg, exe):
    return os.path.join(get_package_prefix(pkg), 'lib', pkg, exe)


def ros_args(params):
    out = ['--ros-args']
    for k, v in params.items():
        if isinstance(v, bool):
            v = 'true' if v else 'false'
        elif isinstance(v, (list, tuple)):
            v = '[' + ','.join(repr(float(x)) for x in v) + ']'
        elif v == '':
            v = "''"                # YAML's empty string (rcl cannot parse 'k:=')
        out += ['-p', f'{k}:={v}']
    return out


LAST_BESTS_GRACE = 5.0   # [s] of wall time to wait for the last iteration's bests
STAGGER_BASE = 5.0   # [s] of sim time before the first staggered robot starts
LOCKSTEP_WAIT = 2.0  # [wall s] a robot holds a reading for relative positions / bests
RECORD_SETTLE = 0.5  # [s] of wall time a phase's last messages get to reach the recorder
CHECK_PERIOD = 0.1   # [s] of wall time between checks of progress, children and the end


class ChildFailed(Exception):
    pass


class SwarmRun:
    def __init__(self, opts, env):
        self.o = opts
        self.out = os.path.abspath(opts.out)
        os.makedirs(self.out, exist_ok=True)
        os.makedirs(os.path.join(self.out, 'state'), exist_ok=True)
        self.procs = ProcessGroup(env, os.path.join(self.out, 'logs'))
        self.state_dir = os.path.join(self.out, 'state')
        self.tap_dir = os.path.join(self.state_dir, 'taps')    # --record: the simulator's taps
        self.interrupted = False
        self.wall0 = time.monotonic()
        self.restarts = {}        # child name -> times restarted (summary.json "restarts")
        self.pids_path = os.path.join(self.out, 'pids.json')
        self.procs.on_start = self._write_pids
        # signed swarm messages: a key pair per robot and a nonce, new for every run
        self.key_dir = os.path.join(self.out, 'keys')
        self.run_nonce = provision_run(self.key_dir, opts.robots)

    def _write_pids(self):
        """out/pids.json: {child name: pid (= its process group)} of the children running now,
        rewritten at every start and restart (for fault injection and debugging)."""
        pids = {n: c.proc.pid for n, c in self.procs.children.items()
                if c.proc is not None and c.proc.poll() is None}
        tmp = self.pids_path + '.tmp'
        with open(tmp, 'w') as f:
            json.dump(pids, f)
        os.replace(tmp, self.pids_path)

    # --- children ------------------------------------------------------------------
    def start_sim(self, robots, **extra):
        o = self.o
        self.procs.start('arena_sim', [executable('arena_sim', 'arena_sim')] + ros_args(dict(
            robots=robots, seed=o.seed, **extra, mode=o.mode, realtime_factor=o.realtime_factor,
            ir_model=o.ir_model, bumper_radius=o.bumper_radius,
            step_timeout=o.step_timeout, clock_every=o.clock_every, wait_for_recorder=o.record,
            pose_log=self.poses.path(self.monitor.phase),      # ground truth of this phase
            tap=self._tap_path() if o.record else '',
            rejections_file=os.path.join(self.state_dir, 'rejections_arena_sim.json'))))

    def start_relpos(self, robots):
        o = self.o
        self.procs.start('relpos_emulator', [executable('relpos_emulator', 'relpos_emulator')]
                         + ros_args(dict(robots=robots, seed=o.seed, occlusion=o.occlusion,
                                         relpos_max_range=o.relpos_max_range, use_sim_time=True,
                                         relpos_range_noise=o.relpos_range_noise,
                                         relpos_bearing_noise_deg=(
                                             3.0 if o.relpos_range_noise else 0.0),
                                         body_radius=o.bumper_radius,
                                         rejections_file=os.path.join(
                                             self.state_dir, 'rejections_relpos_emulator.json'))))

    def start_robot(self, r, robots, **extra):
        o = self.o
        params = dict(robot_id=r, robots=robots, particles=o.particles,
                      iterations=o.iterations, eval_seconds=o.eval_seconds,
                      shuffle_seconds=o.shuffle_seconds, shuffle=o.shuffle,
                      neighborhood=o.neighborhood, radius=o.radius, seed=o.seed,
                      final_select_repeats=0 if o.skip_final else o.final_select_repeats,
                      use_sim_time=True, key_dir=self.key_dir,   # nonce: in its keyring
                      # lockstep: wait for what a segment end needs (the engine's numbers)
                      lockstep_wait=LOCKSTEP_WAIT if o.mode == 'lockstep' else 0.0,
                      # sim time trails the readings by up to a /clock period
                      future_tolerance=max(robot_spec.SPEC['future_tolerance'].default,
                                           2 * o.clock_every * CONTROL_DT))
        if o.stagger:   # loosely synchronised robots: robot r starts r x stagger s later
            params['start_time'] = STAGGER_BASE + r * float(o.stagger)
        elif o.sync_spread:     # the engine's rule: U[0, spread) s each (seeds.start_offsets)
            params['start_time'] = seeds.start_offsets(o.seed, robots, o.sync_spread)[r]
        params.update(extra)
        self.procs.start(f'robot_{r}', [executable('dpso_robot', 'robot')] + ros_args(params)
                         + ['-r', f'__ns:=/robot_{r}'])

    # --- waiting ----------------------------------------------------------------------
    def wait(self, done, progress, robot_names):
        """Spin the monitor until done(); handle children that exit: with --on-child-exit
        restart every child (robots, arena_sim, relpos_emulator) is started again with the same
        arguments (a robot resumes from its checkpoint, the simulator starts again at sim time
        0 and the robots take it as a new time base); with stop the run ends (exit code 3)."""
        deadline = self.wall0 + self.o.timeout
        m, shown, checked = self.monitor, 0.0, 0.0
        while True:
            # messages (true poses every control step) one by one; everything else at most
            # every CHECK_PERIOD, so the orchestrator costs the lockstep next to nothing
            self.executor.spin_once(timeout_sec=CHECK_PERIOD)
            if time.monotonic() - checked < CHECK_PERIOD:
                continue
            checked = time.monotonic()
            while True:                     # drain what is queued before doing anything else
                before = m.callbacks
                self.executor.spin_once(timeout_sec=0.0)
                if m.callbacks == before:
                    break
            if done():
                return
            if time.monotonic() - shown > 0.5:
                progress()
                shown = time.monotonic()
            if self.interrupted:
                raise KeyboardInterrupt
            if time.monotonic() > deadline:
                raise TimeoutError(f'run exceeded --timeout {self.o.timeout:g} s')
            for name, rc in self.procs.exited():
                if self.o.on_child_exit == 'restart':
                    what = 'from its checkpoint' if name in robot_names else 'with the same ' \
                        'arguments'
                    msg = f'{name} exited with code {rc}: restarting it {what}'
                    tqdm.write(msg)
                    self.procs.note(name, f'--- scripts/run: {msg} ---')
                    self.restarts[name] = self.restarts.get(name, 0) + 1
                    self.procs.restart(name)
                else:
                    raise ChildFailed(f'{name} exited with code {rc} '
                                      f'(log: {self.procs.children[name].log_path})')

    # --- phases ----------------------------------------------------------------------
    def learn(self):
        o = self.o
        final = 0 if o.skip_final else o.final_select_repeats
        total = sum(protocol.evaluation_plan(o.robots, o.particles, o.iterations, final))
        self.start_sim(o.robots)
        if o.neighborhood != 'lbest':      # lbest never uses relative positions: no emulator
            self.start_relpos(o.robots)
        for r in range(o.robots):
            self.start_robot(r, o.robots, state_dir=self.state_dir)
        m = self.monitor
        bar = tqdm(total=total, desc='learning', unit='eval', dynamic_ncols=True, mininterval=1.0)

        def progress():
            hist = m.history()
            if hist:
                h = hist[-1]
                bar.set_postfix_str(f"iteration {h['iteration']}/{o.iterations} "
                                    f"best {h['best']:.3f} mean {h['mean']:.3f} "
                                    f"sim {m.sim_seconds:.0f}s", refresh=False)
            bar.update(m.count('learn') - bar.n)
        names = {f'robot_{r}' for r in range(o.robots)}
        finished = []

        def done():
            if m.done_robots() < o.robots:
                return False
            # the last records and bests may still be on their way: wait for them (a few s;
            # a robot that realigned with the swarm skipped some evaluations for good)
            if not finished:
                finished.append(time.monotonic())
            complete = len(m.bests.get(o.iterations, {})) >= o.particles and \
                m.count('learn') >= total
            return complete or time.monotonic() - finished[0] > LAST_BESTS_GRACE
        self.wait(done, progress, names)
        bar.close()
        self.procs.stop()

    def test_fixed(self, weights, robots, label):
        """One test of the final protocol, label 'alone' or 'team' (its seeds: protocol.py)."""
        o = self.o
        self.monitor.reset(robots, label, max_records=2 * o.final_test_repeats)
        self.start_sim(robots, final_test=label)
        for r in range(robots):
            self.start_robot(r, robots, task='test', test_weights=list(weights),
                             final_test_repeats=o.final_test_repeats, final_test=label)
        total = robots * o.final_test_repeats
        bar = tqdm(total=total, desc=label, unit='eval', dynamic_ncols=True, mininterval=1.0)

        def progress():
            bar.update(self.monitor.count(label) - bar.n)
        self.wait(lambda: self.monitor.count(label) >= total, progress,
                  {f'robot_{r}' for r in range(robots)})
        bar.close()
        self.procs.stop()
        per_robot = {}
        for e in self.monitor.evaluations:
            if e['phase'] == label:
                per_robot.setdefault(e['robot'], []).append(e['performance'])
        # scores: repeats x robots, in robot order
        return protocol.final_test_result(
            [list(x) for x in zip(*(per_robot[r][:o.final_test_repeats]
                                    for r in sorted(per_robot)))])

    def final_protocol(self):
        scores, weights = {}, {}
        for e in self.monitor.evaluations:
            if e['kind'] == 'select':
                scores.setdefault(e['particle'], []).append(e['performance'])
                weights[e['particle']] = e['weights']
        means = selection_means(scores)
        best = protocol.selected(means)
        w = weights[best]
        alone = self.test_fixed(w, 1, 'alone')
        team = self.test_fixed(w, self.o.robots, 'team')
        return protocol.final_result(w, best, means, alone, team)

    # --- the whole run -------------------------------------------------------------------
    def execute(self):
        prev = signal.signal(signal.SIGINT, self._on_sigint)
        signal.signal(signal.SIGTERM, self._on_sigint)
        # our handlers, not rclpy's: Ctrl-C must stop the children and still write the outputs
        rclpy.init(signal_handler_options=SignalHandlerOptions.NO)
        o = self.o
        final = 0 if o.skip_final else o.final_select_repeats
        per_robot = max(protocol.evaluation_plan(o.robots, o.particles, o.iterations, final))
        self.monitor = SwarmMonitor(o.robots, o.particles, iterations=o.iterations,
                                    key_dir=self.key_dir, run_nonce=self.run_nonce,
                                    max_records=2 * per_robot)   # a restart may redo some
        self.executor = make_executor()     # the EventsExecutor: poses arrive every step
        self.executor.add_node(self.monitor)
        self.poses = pose_log.PoseLog(os.path.join(self.out, 'poses'))
        gc.freeze()     # modules and set-up live for the whole run: the collector skips them
        code, status, final = 0, 'completed', None
        try:
            if self.o.record:
                self.start_recorder()
            self.learn()
            if not self.o.skip_final:
                final = self.final_protocol()
        except (KeyboardInterrupt, ExternalShutdownException):
            code, status = 130, 'interrupted'
        except ChildFailed as e:
            code, status = 3, f'child failed: {e}'
        except TimeoutError as e:
            code, status = 4, str(e)
        finally:
            self.procs.stop()
            self.stop_recorder()
            self.write_outputs(status, final)
            self.write_pictures(final)
            self.monitor.destroy_node()
            rclpy.try_shutdown()
            signal.signal(signal.SIGINT, prev)
        print(f'run {status}; results in {self.out}', flush=True)
        return code

    # --- recording and pictures ------------------------------------------------------
    def _tap_path(self):
        """The simulator's record of its own streams in this phase (merged into the bag)."""
        return os.path.join(self.tap_dir, f'{self.monitor.phase}.tap')

    def start_recorder(self):
        """The bag recorder (recorder.py) in OUT/bag, running through every phase. The
        simulator, told to wait for it (wait_for_recorder), steps only once the recorder has
        matched every stream, so the run goes on starting meanwhile."""
        bag = os.path.join(self.out, 'bag')
        shutil.rmtree(bag, ignore_errors=True)     # a previous run's outputs are replaced
        shutil.rmtree(self.tap_dir, ignore_errors=True)
        self.rec_procs = ProcessGroup(self.procs.env, os.path.join(self.out, 'logs'))
        self.procs.settle = RECORD_SETTLE
        self.rec_procs.start('recorder', [executable('dpso_experiments', 'recorder')]
                             + ros_args(dict(robots=self.o.robots, bag=bag,
                                             tap_dir=self.tap_dir)))

    def stop_recorder(self):
        if getattr(self, 'rec_procs', None) is not None:
            for name, rc in self.rec_procs.exited():
                tqdm.write(f'the recorder exited early (code {rc}): the bag is incomplete '
                           f'(log: logs/recorder.log)')
            self.rec_procs.stop(grace=60.0)        # it drains its queues and closes the bag
            if os.path.exists(os.path.join(self.out, 'bag', 'metadata.yaml')):
                shutil.rmtree(self.tap_dir, ignore_errors=True)    # merged into the bag
            self.rec_procs = None

    def write_pictures(self, final):
        """trajectories.png, arena.gif (trajectories.py) from the true poses of the run."""
        try:
            phases = ('alone', 'team') if final is not None else ('learn',)
            panels = trajectories.run_panels(self.poses.track(phases), self.monitor.evaluations,
                                             self.o.eval_seconds, final is not None)
            trajectories.write_run_pictures(self.out, panels, f'{self.o.robots} robots, '
                                            f'{self.o.neighborhood}, seed {self.o.seed}')
        except Exception as e:  # noqa: BLE001 - pictures must not cost the run its results
            tqdm.write(f'trajectories not drawn: {e!r}')

    def _on_sigint(self, *_):
        self.interrupted = True

    def _rejections(self):
        """Rejected input per receiver and reason: the robots' state/rejections_robot_<i>.json
        and the monitor's own count of particle bests it did not record."""
        out = {}
        for r in range(self.o.robots):
            path = os.path.join(self.state_dir, f'rejections_robot_{r}.json')
            try:
                with open(path) as f:
                    out[f'robot_{r}'] = json.load(f)['rejected']
            except (OSError, ValueError, KeyError):
                pass
        for name in ('arena_sim', 'relpos_emulator'):
            try:
                with open(os.path.join(self.state_dir, f'rejections_{name}.json')) as f:
                    out[name] = json.load(f)['rejected']
            except (OSError, ValueError, KeyError):
                pass
        out['monitor'] = dict(sorted(self.monitor.rejected.items()))
        return out

    def _timing(self):
        """startup_seconds: wall s from scripts/run's start to the first simulated step;
        learning_realtime_factor: sim s per wall s of the learning phase from that step on."""
        t = self.poses.timing('learn')
        if t is None:
            return dict(startup_seconds=None, learning_realtime_factor=None)
        first, sim, wall = t
        return dict(startup_seconds=first - self.wall0,
                    learning_realtime_factor=sim / wall if wall > 0 else None)

    def write_outputs(self, status, final):
        m, o = self.monitor, self.o
        hist = m.history()
        fb = m.final_best()
        summary = dict(
            status=status, config=vars(o),
            iterations_completed=max((h['iteration'] for h in hist), default=-1),
            best_performance=None if fb is None else float(fb[0]),
            best_particle=None if fb is None else int(fb[1]),
            best_weights=None if fb is None else [float(x) for x in fb[2]],
            sim_seconds=float(m.sim_seconds), wall_seconds=time.monotonic() - self.wall0,
            history=hist, final=final,
            evaluations=len(m.evaluations),
            restarts=dict(sorted(self.restarts.items())),
            rejected=self._rejections())
        summary.update(self._timing())
        if final is not None:
            summary['best_weights'] = final['best_weights']
        with open(os.path.join(self.out, 'summary.json'), 'w') as f:
            json.dump(summary, f, indent=1)
        with open(os.path.join(self.out, 'evaluations.csv'), 'w', newline='') as f:
            w = csv.writer(f)
            w.writerow(['phase', 'robot', 'particle', 'iteration', 'kind', 'performance',
                        'sim_time'])
            for e in m.evaluations:
                w.writerow([e['phase'], e['robot'], e['particle'], e['iteration'], e['kind'],
                            repr(e['performance']), f"{e['sim_time']:.3f}"])
        if hist:
            plot_history(hist, self.out, title=f'{o.robots} robots, {o.neighborhood}')
