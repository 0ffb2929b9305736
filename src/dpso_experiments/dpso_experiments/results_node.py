"""The launch path's results node (swarm.launch.py starts one per phase): watches the swarm
channel like scripts/run does (monitor.py, phases.py), prints progress lines, writes OUT's
summary.json, evaluations.csv, plots and pictures (results.py), and exits 0 when its phase is
done; the launch file then stops the phase's nodes and starts the next phase, or, after the
last, ends the launch. What the earlier phases found comes from OUT/state/results.json.

Exit codes: 0 its phase done, or stopped by Ctrl-C / SIGTERM (summary.json says 'interrupted');
2 bad parameters or options; 4 the run's timeout passed."""
import json
import os
import sys
import time

import rclpy
from rclpy.node import Node
from rclpy.signals import SignalHandlerOptions

from dpso_common.config import ConfigError
from dpso_common.params import declare
from dpso_common.spin import StopSignal, make_executor

from . import phases, run_nodes
from .monitor import SwarmMonitor
from .results import RunResults
from .spec import RESULTS


def last_phase(o):
    return 'learn' if run_nodes.final_select(o) == 0 else 'team'


class SimRestarts:
    """The simulator's respawns as the launch file counts them (OUT/state/restarts.json,
    written when it sees the simulator die, RESPAWN_DELAY before the new one starts): new()
    says how many happened since the last call (none at the start: earlier phases')."""

    def __init__(self, path):
        self.path = path
        self.seen = self._count()

    def _count(self):
        try:
            n = run_nodes.load_state_file(self.path, {}).get('arena_sim', 0)
        except AttributeError:          # not a JSON object
            return 0
        return n if isinstance(n, int) and n >= 0 else 0

    def new(self):
        n = self._count()
        k, self.seen = max(0, n - self.seen), max(self.seen, n)
        return k


class PhaseResults:
    def __init__(self, node, out, phase, stop):
        self.node, self.out, self.phase, self.stop = node, out, phase, stop
        self.o = run_nodes.load_state_file(run_nodes.options_path(out), None)
        if self.o is None:
            raise ConfigError(f'out: no run options in {run_nodes.options_path(out)} '
                              '(swarm.launch.py writes them)')
        o = self.o
        self.results = RunResults(out, o)
        self.results.load()         # the run's start, what earlier phases found
        per_robot = run_nodes.learn_evaluations(o)
        self.monitor = SwarmMonitor(o['robots'], o['particles'], iterations=o['iterations'],
                                    key_dir=o['key_dir'], run_nonce=o['run_nonce'],
                                    max_records=2 * per_robot,   # a respawn may redo some
                                    watch_emulator=run_nodes.watches_emulator(o))
        if phase != 'learn':
            self.monitor.reset(run_nodes.phase_robots(o, phase), phase,
                               max_records=2 * o['final_test_repeats'])
        self.results.monitor = self.monitor
        self.sim_restarts = SimRestarts(run_nodes.restarts_path(out))
        self.heard_written = (None, 0.0)     # (what, when) heard.json last said

    def check(self):
        if self.stop:
            raise KeyboardInterrupt
        for _ in range(self.sim_restarts.new()):    # its clock starts again at 0
            self.monitor.simulator_restarted()
        self._write_heard()
        if time.monotonic() > self.results.wall0 + self.o['timeout']:
            raise TimeoutError(f"run exceeded timeout {self.o['timeout']:g} s")

    def _write_heard(self):
        """OUT/state/heard.json for the launch file's rejoin watch, at most twice a second."""
        heard, now = dict(self.monitor.heard), time.monotonic()
        if heard == self.heard_written[0] or now - self.heard_written[1] < 0.5:
            return
        path = run_nodes.heard_path(self.out)
        with open(path + '.tmp', 'w') as f:
            json.dump(heard, f)
        os.replace(path + '.tmp', path)
        self.heard_written = (heard, now)

    def run(self, executor):
        log = self.node.get_logger()
        code, status, final = 0, 'running', None
        last = self.phase == last_phase(self.o)
        try:
            phases.watch(executor, self.monitor, phases.Phase(self.monitor, self.o, self.phase),
                         self.check)
            if last:
                final = None if self.phase == 'learn' else self.results.final()
                status = 'completed'
        except KeyboardInterrupt:
            status = 'interrupted'
            failure = _load_text(run_nodes.failure_path(self.out))
            if failure:
                status = f'child failed: {failure}'
        except TimeoutError as e:
            code, status = 4, str(e)
        load, out = run_nodes.load_state_file, self.out
        self.results.restarts = load(run_nodes.restarts_path(out), {})
        self.results.rejoin_retries = load(run_nodes.rejoin_retries_path(out), {})
        self.results.write(status, final)
        if status == 'running':
            self.results.save(done=self.phase)   # the next phase's process goes on from here
        else:
            self.results.write_pictures(final, log=log.warn)
        warning = self.results.lockstep_warning()
        if warning and status != 'running':
            log.warn(warning)
        log.info(f"{self.phase}: {status}; results in {self.out}")
        return code


def _load_text(path):
    try:
        with open(path) as f:
            return f.read().strip()
    except OSError:
        return ''


def main(args=None):
    rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
    stop = StopSignal()
    node, code = Node('dpso_results'), 0
    executor = make_executor()
    try:
        p = declare(node, RESULTS)
        try:
            run = PhaseResults(node, os.path.abspath(p['out']), p['phase'], stop)
        except (ConfigError, OSError, ValueError, KeyError) as e:
            node.get_logger().fatal(f'bad options: {e}')
            raise SystemExit(2)
        executor.add_node(node)
        executor.add_node(run.monitor)
        code = run.run(executor)
        run.monitor.destroy_node()
    except SystemExit as e:
        code = e.code
    finally:
        executor.shutdown(timeout_sec=1.0)
        node.destroy_node()
        rclpy.try_shutdown()
    sys.exit(code)


if __name__ == '__main__':
    main()
