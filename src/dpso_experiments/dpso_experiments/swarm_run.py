"""The phases of a distributed run: learning, then the end protocol (Sec. 3.1): selection of
the best candidate (5 runs each), 40 runs of it alone, 40 runs with the whole team running it.
What is evaluated, the selection rule, the tests' seeds and the result are protocol.py's (the
headless engine's too)."""
import gc
import json
import os
import shutil
import signal
import subprocess
import time

import rclpy
from rclpy.executors import ExternalShutdownException
from rclpy.signals import SignalHandlerOptions
from tqdm import tqdm

from arena_sim import spec as sim_spec
from dpso_robot.signing import provision_run
from dpso_common.spin import make_executor

from . import phases, run_nodes
from .arena_changes import ArenaChangeRequests, RefusedChange
from .monitor import SwarmMonitor
from .processes import ProcessGroup, executable
from .rejoin import RejoinWatch
from .results import RunResults
from .shm import PortReservation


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


RECORD_SETTLE = 0.5  # [s] of wall time a phase's last messages get to reach the recorder


class ChildFailed(Exception):
    pass


class SwarmRun:
    def __init__(self, opts, env, wall0=None, forks=None):
        """forks: a forkserver.ForkServer for the nodes (closed at the end), or None."""
        self.o = opts
        self.out = os.path.abspath(opts.out)
        os.makedirs(self.out, exist_ok=True)
        os.makedirs(run_nodes.state_dir(self.out), exist_ok=True)
        self.forks = forks
        self.procs = ProcessGroup(env, os.path.join(self.out, 'logs'), opts.prefix, forks)
        self.tap_dir = run_nodes.tap_dir(self.out)    # --record: the simulator's taps
        self.interrupted = False
        self.results = RunResults(self.out, vars(opts), wall0)   # its restarts: summary's
        self.wall0 = self.results.wall0
        self.pids_path = os.path.join(self.out, 'pids.json')
        self.procs.on_start = self._write_pids
        # signed swarm messages: a key pair per robot and a nonce, new for every run
        self.key_dir = run_nodes.key_dir(self.out)
        self.run_nonce = provision_run(self.key_dir, opts.robots)
        self.arena_plan = run_nodes.arena_plan(vars(opts))    # --continuous: {iteration: posts}
        self.arena_changes = None                            # its ArenaChangeRequests
        self.ports = PortReservation(env.get('ROS_DOMAIN_ID') or 0)   # shm.py, on restarts
        self.rejoin = RejoinWatch(                          # restarted children (rejoin.py)
            opts.rejoin_timeout, sim_grace=sim_spec.SPEC['startup_timeout'].default,
            retries=self.results.rejoin_retries)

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
    def start_phase(self, phase, weights=None):
        """The phase's nodes, with the parameters the launch file gives them (run_nodes.py)."""
        o, out = vars(self.o), self.out
        self.procs.start('arena_sim', [executable('arena_sim', 'arena_sim')]
                         + ros_args(run_nodes.sim_params(o, out, phase)))
        if phase == 'learn' and run_nodes.needs_relpos(o):
            self.procs.start('relpos_emulator', [executable('relpos_emulator',
                                                            'relpos_emulator')]
                             + ros_args(run_nodes.relpos_params(o, out)))
        for r in range(run_nodes.phase_robots(o, phase)):
            params = run_nodes.robot_params(o, out, r, phase, self.key_dir, weights)
            self.procs.start(f'robot_{r}', [executable('dpso_robot', 'robot')]
                             + ros_args(params) + ['-r', f'__ns:=/robot_{r}'],
                             cpus=run_nodes.robot_cpus(o, r))

    def _check(self):
        """Handle children that exit: with --on-child-exit restart every child (robots,
        arena_sim, relpos_emulator) is started again with the same arguments (a robot resumes
        from its checkpoint, the simulator starts again at sim time 0 and the robots take it as
        a new time base); with stop the run ends (exit code 3). A restarted robot, simulator
        or emulator that has not rejoined within --rejoin-timeout is started again (rejoin.py)."""
        if self.interrupted:
            raise KeyboardInterrupt
        if self.arena_changes and self.monitor.phase == 'learn':
            try:
                self.arena_changes.tick()
            except RefusedChange as e:
                raise ChildFailed(str(e)) from None
        if time.monotonic() > self.wall0 + self.o.timeout:
            raise TimeoutError(f'run exceeded --timeout {self.o.timeout:g} s')
        for name, rc in self.procs.exited():
            if self.o.on_child_exit != 'restart':
                raise ChildFailed(f'{name} exited with code {rc} '
                                  f'(log: {self.procs.children[name].log_path})')
            what = 'from its checkpoint' if name.startswith('robot_') else \
                'with the same arguments'
            self._restart(name, f'{name} exited with code {rc}: restarting it {what}')
        now = time.monotonic()
        for name in self.rejoin.overdue(now, self.monitor.heard):
            waited = now - self.rejoin.pending[name]
            if not self.rejoin.retry(name):
                raise ChildFailed(f'{name} was restarted and has not rejoined the run, '
                                  f'{self.rejoin.max_retries} times again either (log: '
                                  f'{self.procs.children[name].log_path})')
            self.procs.kill(name)
            try:
                self.procs.children[name].proc.wait(timeout=5.0)
            except subprocess.TimeoutExpired:
                pass
            self._restart(name, f'{name} has not rejoined the run {waited:.0f} s after its '
                                f'restart (--rejoin-timeout {self.o.rejoin_timeout:g} s'
                                f'{" + its startup_timeout" if name == "arena_sim" else ""}): '
                                'restarting it again')

    def _restart(self, name, msg):
        tqdm.write(msg)
        self.procs.note(name, f'--- scripts/run: {msg} ---')
        self.results.restarts[name] = self.results.restarts.get(name, 0) + 1
        if name == 'arena_sim':
            if self.arena_changes:
                self.arena_changes.simulator_restarted(self.monitor.last_stamp)
            self.monitor.simulator_restarted()
        self.ports.hold_free()          # the dead child's ports: the new one takes others
        self.procs.restart(name)
        self.rejoin.restarted(name, time.monotonic())

    # --- phases ----------------------------------------------------------------------
    def run_phase(self, phase, weights=None):
        """One phase (run_nodes.PHASES) from the start of its nodes to their end."""
        o = vars(self.o)
        if phase != 'learn':
            self.monitor.reset(run_nodes.phase_robots(o, phase), phase,
                               max_records=2 * o['final_test_repeats'])
        self.start_phase(phase, weights)
        phases.watch(self.executor, self.monitor, phases.Phase(self.monitor, o, phase),
                     self._check)
        self.procs.stop()
        self.rejoin.clear()
        phases.drain(self.executor, self.monitor)

    def final_protocol(self):
        _, _, w = self.results.selection()
        self.run_phase('alone', w)
        self.run_phase('team', w)
        return self.results.final()

    # --- the whole run -------------------------------------------------------------------
    def execute(self):
        prev = signal.signal(signal.SIGINT, self._on_sigint)
        signal.signal(signal.SIGTERM, self._on_sigint)
        # our handlers, not rclpy's: Ctrl-C must stop the children and still write the outputs
        rclpy.init(signal_handler_options=SignalHandlerOptions.NO)
        o = self.o
        per_robot = run_nodes.learn_evaluations(vars(o))
        self.monitor = SwarmMonitor(o.robots, o.particles, iterations=o.iterations,
                                    key_dir=self.key_dir, run_nonce=self.run_nonce,
                                    max_records=2 * per_robot,   # a restart may redo some
                                    watch_emulator=run_nodes.watches_emulator(vars(o)))
        if self.arena_plan:     # before the executor takes the node: it serves what it finds
            self.arena_changes = ArenaChangeRequests(self.monitor, vars(o), self.arena_plan,
                                                     self.results.changes)
        self.executor = make_executor()     # the EventsExecutor (spin.make_executor)
        self.executor.add_node(self.monitor)
        self.results.monitor = self.monitor
        gc.freeze()     # modules and set-up live for the whole run: the collector skips them
        code, status, final = 0, 'completed', None
        try:
            if self.o.record:
                self.start_recorder()
            self.run_phase('learn')
            if not run_nodes.skip_end(vars(self.o)):
                final = self.final_protocol()
        except (KeyboardInterrupt, ExternalShutdownException):
            code, status = 130, 'interrupted'
        except ChildFailed as e:
            code, status = 3, f'child failed: {e}'
        except TimeoutError as e:
            code, status = 4, str(e)
        finally:
            self.procs.stop()
            if self.forks is not None:
                self.forks.close()
            self.stop_recorder()
            self.results.write(status, final)
            self.results.write_pictures(final, log=tqdm.write)
            self.executor.shutdown(timeout_sec=1.0)
            self.monitor.destroy_node()
            rclpy.try_shutdown()
            signal.signal(signal.SIGINT, prev)
        warning = self.results.lockstep_warning()
        if warning:
            print(warning, flush=True)
        print(f'run {status}; results in {self.out}', flush=True)
        return code

    # --- recording ------------------------------------------------------
    def start_recorder(self):
        """The bag recorder (recorder.py) in OUT/bag, running through every phase. The
        simulator, told to wait for it (wait_for_recorder), steps only once the recorder has
        matched every stream, so the run goes on starting meanwhile."""
        params = run_nodes.recorder_params(vars(self.o), self.out)
        shutil.rmtree(params['bag'], ignore_errors=True)   # a previous run's are replaced
        shutil.rmtree(self.tap_dir, ignore_errors=True)
        self.rec_procs = ProcessGroup(self.procs.env, os.path.join(self.out, 'logs'),
                                     self.o.prefix)
        self.procs.settle = RECORD_SETTLE
        self.rec_procs.start('recorder', [executable('dpso_experiments', 'recorder')]
                             + ros_args(params))

    def stop_recorder(self):
        if getattr(self, 'rec_procs', None) is not None:
            for name, rc in self.rec_procs.exited():
                tqdm.write(f'the recorder exited early (code {rc}): the bag is incomplete '
                           f'(log: logs/recorder.log)')
            self.rec_procs.stop(grace=60.0)        # it drains its queues and closes the bag
            if os.path.exists(os.path.join(self.out, 'bag', 'metadata.yaml')):
                shutil.rmtree(self.tap_dir, ignore_errors=True)    # merged into the bag
            self.rec_procs = None

    def _on_sigint(self, *_):
        self.interrupted = True
