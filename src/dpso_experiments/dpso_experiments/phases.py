"""Watching one phase of a distributed run (learning, the test alone, the test with the team):
when it is done, its progress, and the loop that spins the monitor meanwhile. scripts/run
(swarm_run.py) and the launch path (results_node.py) watch their phases with this. No ROS
import: the executor and the monitor come from the caller."""
import sys
import time

from tqdm import tqdm

from . import protocol, run_nodes

LAST_BESTS_GRACE = 5.0   # [s] of wall time to wait for the last iteration's bests
CHECK_PERIOD = 0.1   # [s] of wall time between checks of progress, children and the end
SHOW_EVERY = 0.5     # [s] of wall time between progress updates
LINE_EVERY = 10.0    # [s] of wall time between progress lines (no terminal: a launch log)
SILENCE = 120.0      # [s] of wall time without a message from the swarm that ends a phase


class Silent(TimeoutError):
    """The monitor heard nothing from the robots for SILENCE s: a run that would otherwise wait
    for its timeout (robots that cannot reach the monitor: discovery or transport)."""


class LineBar:
    """tqdm's interface as a line of text every LINE_EVERY s (and on each new iteration), for
    output that is not a terminal: `ros2 launch` shows each line of a node's output."""

    def __init__(self, total, desc, file=None):
        self.total, self.desc, self.n = total, desc, 0
        self.file = file or sys.stdout
        self.postfix, self.shown, self.t0 = '', 0.0, time.monotonic()
        self.last = None        # (n, postfix) of the last line shown

    def set_postfix_str(self, text, refresh=False):
        new = text.split(' best')[0] != self.postfix.split(' best')[0]   # another iteration
        self.postfix = text
        if new:
            self.shown = 0.0

    def update(self, k):
        self.n += k
        if time.monotonic() - self.shown >= LINE_EVERY:
            self.show()

    def show(self):
        self.shown, self.last = time.monotonic(), (self.n, self.postfix)
        wall = self.shown - self.t0
        left = ''
        if 0 < self.n < self.total:
            t = wall * (self.total - self.n) / self.n
            left = f', ~{t:.0f} s left' if t < 90 else f', ~{t / 60:.0f} min left'
        pct = 100.0 * self.n / self.total if self.total else 100.0
        print(f'{self.desc}: {self.n}/{self.total} evaluations ({pct:.0f} %){left}'
              f'{"; " + self.postfix if self.postfix else ""}', file=self.file, flush=True)

    def close(self):
        if self.last != (self.n, self.postfix):
            self.show()


def bar(total, desc):
    """A progress bar on a terminal, progress lines otherwise."""
    if sys.stdout.isatty():
        return tqdm(total=total, desc=desc, unit='eval', dynamic_ncols=True, mininterval=1.0)
    return LineBar(total, desc)


class Phase:
    """One phase's end and progress, from the monitor's records."""

    def __init__(self, monitor, o, phase):
        self.m, self.o, self.phase = monitor, o, phase
        if phase == 'learn':
            self.total = sum(protocol.evaluation_plan(o['robots'], o['particles'],
                                                      o['iterations'], run_nodes.final_select(o)))
        else:
            self.total = run_nodes.phase_robots(o, phase) * o['final_test_repeats']
        self.finished = None
        self.bar = bar(self.total, 'learning' if phase == 'learn' else phase)

    def done(self):
        m, o = self.m, self.o
        if self.phase != 'learn':
            return m.count(self.phase) >= self.total
        if m.done_robots() < o['robots']:
            return False
        # the last records and bests may still be on their way: wait for them (a few s; a
        # robot that realigned with the swarm skipped some evaluations for good)
        if self.finished is None:
            self.finished = time.monotonic()
        complete = len(m.bests.get(o['iterations'], {})) >= o['particles'] and \
            m.count('learn') >= self.total
        return complete or time.monotonic() - self.finished > LAST_BESTS_GRACE

    def progress(self):
        m = self.m
        if self.phase == 'learn':
            hist = m.history(diversity=False)
            if hist:
                h = hist[-1]
                self.bar.set_postfix_str(f"iteration {h['iteration']}/{self.o['iterations']} "
                                         f"best {h['best']:.3f} mean {h['mean']:.3f} "
                                         f"sim {m.sim_seconds:.0f}s", refresh=False)
        self.bar.update(m.count(self.phase) - self.bar.n)

    def close(self):
        self.progress()
        self.bar.close()


def watch(executor, monitor, phase, check):
    """Spin the monitor until the phase is done, showing its progress; check() (called every
    CHECK_PERIOD) raises to end the phase early (interrupted, timed out, a child failed); Silent
    where SILENCE s pass without a message (status, evaluation, best) from the swarm."""
    shown, checked = 0.0, 0.0
    heard, heard_at = monitor.callbacks, time.monotonic()
    while True:
        # messages (statuses, evaluations, bests) one by one; everything else at most
        # every CHECK_PERIOD, so watching costs the lockstep next to nothing
        executor.spin_once(timeout_sec=CHECK_PERIOD)
        if time.monotonic() - checked < CHECK_PERIOD:
            continue
        checked = time.monotonic()
        while True:                     # drain what is queued before doing anything else
            before = monitor.callbacks
            executor.spin_once(timeout_sec=0.0)
            if monitor.callbacks == before:
                break
        if phase.done():
            phase.close()
            return
        if monitor.callbacks != heard:
            heard, heard_at = monitor.callbacks, checked
        elif checked - heard_at > SILENCE:
            raise Silent(f'heard nothing from the robots for {SILENCE:g} s (their messages do '
                         'not reach this process: DDS discovery or transport; the nodes\' logs '
                         'say whether they run)')
        if time.monotonic() - shown > SHOW_EVERY:
            phase.progress()
            shown = time.monotonic()
        check()


def drain(executor, monitor, quiet=0.2, limit=2.0):
    """Hand the monitor what the stopped phase's nodes sent last (statuses of robots that were
    done, a record still on its way): they are that phase's. Spins until `quiet` wall s pass
    without a message, at most `limit` s. Without it they would reach the monitor once the next
    phase has begun, be counted as its own (their stamps, on the old simulator's clock, as its
    sim time) and as rejections where their robot is not in its team."""
    end = time.monotonic() + limit
    heard = time.monotonic()
    while time.monotonic() < end and time.monotonic() - heard < quiet:
        before = monitor.callbacks
        executor.spin_once(timeout_sec=0.05)
        if monitor.callbacks != before:
            heard = time.monotonic()
