"""Spinning a node, for every node of the project (robot, simulator, emulator, adapter).

Ctrl-C and SIGTERM (what `ros2 launch` and scripts/run send) only set a flag (StopSignal): the
spin loop sees it between callbacks, so no callback ever runs on an invalidated context and no
KeyboardInterrupt lands in destroy_node; then the node's last writes, destroy_node, shutdown,
exit code 0. rclpy's own handlers are off (they shut the context down under a running callback).

The EventsExecutor of this rclpy (experimental in Jazzy) is several times faster here, but its
blocking spin() / spin_once() without a timeout never dispatch anything and ignore Ctrl-C. It is
spun in batches: spin_until_future_complete(batch, POLL) dispatches every event that comes
within POLL s in one call into the executor, blocking in the middleware while there is none
(no busy loop). Not returning to Python between two callbacks saves 15 to 20 us of CPU per
message received here, and scripts/bench ros went from 8.7 to 9.8 x (six pairs). A stop signal
completes the batch (Batch), so the executor returns after the callback it interrupted. The
SingleThreadedExecutor (DPSO_EXECUTOR=single forces it) is spun with spin_once and a timeout.

A stop that has not ended the process STOP_REPORT s after the signal writes the stack of every
thread to stderr (faulthandler: "Timeout (0:00:03)!", then each thread's frames), where the
node's log is, and the process goes on stopping: a hang in the middleware or in a last write
shows where it is before scripts/run's SIGKILL (5 s) or launch's ends the process. The signal
is seen by a thread of its own (signal.set_wakeup_fd), so the report comes even where the
main thread never returns to Python.

DPSO_PROFILE=DIR: the node's spin runs under cProfile (timed by the process's CPU time, so that
waiting for messages counts nothing and the middleware's threads count), and on exit the node writes
DIR/<namespace.name>.prof (pstats) and .txt (the top 30 functions by own time); scripts/bench
run --profile DIR uses it to show where a robot's and the simulator's time goes."""
import cProfile
import faulthandler
import gc
import os
import pstats
import signal
import socket
import threading
import time

import rclpy
from rclpy.executors import Executor, ExternalShutdownException, SingleThreadedExecutor
from rclpy.signals import SignalHandlerOptions

POLL = 0.2   # [s] of wall time: the longest a stop request waits to be seen
STOP_REPORT = 3.0   # [s] of wall time after a stop signal: still running, the stacks go to stderr


class StopSignal:
    """SIGINT and SIGTERM set `requested` (and call on_signal, if given), and STOP_REPORT s
    later a process still running writes every thread's stack to stderr; nothing else."""

    def __init__(self, on_signal=None, report_after=STOP_REPORT):
        self.requested = False
        self.on_signal = on_signal
        self.report_after = report_after
        self._batch = None
        for sig in (signal.SIGINT, signal.SIGTERM):
            signal.signal(sig, self._handle)
        self._watch_wakeup()

    def _handle(self, signum, frame):
        self.requested = True
        if self._batch is not None:
            self._batch.complete()          # the executor returns after the running callback
        if self.on_signal is not None:
            self.on_signal(signum)

    def _watch_wakeup(self):
        """A daemon thread that wakes on the C-level signal handler's byte (set_wakeup_fd),
        whatever the main thread is doing, and arms the stack report."""
        r, w = socket.socketpair()
        w.setblocking(False)
        old = signal.set_wakeup_fd(w.fileno(), warn_on_full_buffer=False)
        if old != -1:                   # someone else's (an event loop): leave it alone
            signal.set_wakeup_fd(old)
            r.close()
            w.close()
            return
        self._wake_r, self._wake_w = r, w
        threading.Thread(target=self._watch, name='stop_signal', daemon=True).start()

    def _watch(self):
        try:
            got = self._wake_r.recv(1)  # blocks without the GIL
        except OSError:
            return
        if got:
            faulthandler.dump_traceback_later(self.report_after, exit=False)

    def __bool__(self):
        return self.requested

    def batch(self):
        """A new Batch for one spin_until_future_complete call, which a stop signal completes
        (complete already where a stop was requested)."""
        b = self._batch = Batch()
        if self.requested:
            b.complete()
        return b


class Batch:
    """What the EventsExecutor's spin_until_future_complete waits on: the part of a Future it
    uses (add_done_callback, remove_done_callback, done). Not an rclpy Future, whose
    set_result takes a lock that a signal handler could find held by the code it interrupted."""

    def __init__(self):
        self._done = False
        self._callbacks = []

    def done(self):
        return self._done

    def add_done_callback(self, callback):
        if self._done:
            callback(self)
        else:
            self._callbacks.append(callback)

    def remove_done_callback(self, callback):
        if callback in self._callbacks:
            self._callbacks.remove(callback)

    def complete(self):
        self._done = True
        callbacks, self._callbacks = self._callbacks, []
        for callback in callbacks:
            callback(self)


def make_executor():
    if os.environ.get('DPSO_EXECUTOR', '') == 'single':
        return SingleThreadedExecutor()
    try:
        from rclpy.experimental import EventsExecutor
        return EventsExecutor()
    except Exception:  # noqa: BLE001 - older rclpy, or it failed to construct
        return SingleThreadedExecutor()


def spin(node, stop, executor=None):
    """Spin node until stop (a StopSignal) is requested or the context is shut down."""
    executor = executor or make_executor()
    executor.add_node(node)
    batched = not isinstance(executor, Executor)    # the EventsExecutor (see the module doc)
    try:
        while executor.context.ok() and not stop.requested:
            if batched:
                executor.spin_until_future_complete(stop.batch(), timeout_sec=POLL)
            else:
                executor.spin_once(timeout_sec=POLL)
    finally:
        executor.remove_node(node)
        try:
            executor.shutdown(timeout_sec=1.0)
        except Exception:  # noqa: BLE001 - an executor that cannot shut down has nothing left
            pass


def run_node(make_node, args=None, on_exit=None):
    """main() of every node: init, spin until Ctrl-C, SIGTERM or shutdown, then on_exit(node)
    (e.g. a last write of its counters, a last zero command) while the context is still valid,
    destroy the node, shut down; exit code 0 (SystemExit from make_node keeps its code),
    whatever stop signals come while it exits."""
    rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
    stop = StopSignal()
    node = None
    try:
        node = make_node()
        gc.freeze()     # what exists now lives as long as the node: no collector scans of it
        profile_dir = os.environ.get('DPSO_PROFILE')
        if profile_dir:
            profiled(node, profile_dir, lambda: spin(node, stop))
        else:
            spin(node, stop)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        if node is not None:
            if on_exit is not None:
                on_exit(node)
            node.destroy_node()
        rclpy.try_shutdown()
        # nothing is left to stop: a stop signal from now on is ignored, not fatal. Python's
        # finalisation resets a handler of its own to the default (a second Ctrl-C, e.g. a
        # terminal's after launch's, then killed the exiting node: code -2), not an ignored one
        for sig in (signal.SIGINT, signal.SIGTERM):
            signal.signal(sig, signal.SIG_IGN)


def profiled(node, directory, work, top=30):
    """work() under cProfile; its stats to directory/<namespace.name>.prof and .txt."""
    prof = cProfile.Profile(time.process_time)    # CPU of all its threads, not wall time
    try:
        prof.runcall(work)
    finally:
        name = node.get_fully_qualified_name().strip('/').replace('/', '.')
        os.makedirs(directory, exist_ok=True)
        path = os.path.join(directory, name)
        prof.dump_stats(path + '.prof')
        with open(path + '.txt', 'w') as f:
            pstats.Stats(prof, stream=f).sort_stats('tottime').print_stats(top)
