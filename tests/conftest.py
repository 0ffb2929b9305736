"""Shared fixtures. Tests that start ROS processes get their own ROS_DOMAIN_ID, localhost-only
discovery, and a process group that is killed when the test ends."""
import os
import signal
import subprocess
import sys
import time

import pytest

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
HELPERS = os.path.join(ROOT, 'tests', 'ros_helpers')


def _domain_id(offset=0):
    # 1..100, different for parallel pytest runs (pid) and for each test in a run (offset).
    return 1 + (os.getpid() * 7 + offset) % 100


class Processes:
    """Starts processes in their own process group and ends every one of them."""

    def __init__(self, env):
        self.env = env
        self.procs = []

    def start(self, args, log_path=None, **kw):
        out = open(log_path, 'w') if log_path else subprocess.DEVNULL
        p = subprocess.Popen(args, env=kw.pop('env', self.env), stdout=kw.pop('stdout', out),
                             stderr=kw.pop('stderr', subprocess.STDOUT), start_new_session=True,
                             **kw)
        self.procs.append(p)
        return p

    def start_helper(self, script, *args, log_path=None, **kw):
        """A script of tests/ros_helpers (it imports its siblings there), args as strings."""
        env = dict(self.env, PYTHONPATH=HELPERS + os.pathsep + self.env.get('PYTHONPATH', ''))
        return self.start([sys.executable, os.path.join(HELPERS, script), *map(str, args)],
                          log_path=log_path, env=env, **kw)

    def stop_run(self, run):
        """End a scripts/run that is still going (a failed test) with Ctrl-C, so that it stops
        its children (a SIGKILL would leave them running), then kill what is left."""
        if run.poll() is None:
            self.kill(run, signal.SIGINT)
            try:
                run.wait(timeout=30)
            except subprocess.TimeoutExpired:
                pass
        self.kill(run)

    def read_until(self, p, marker, max_lines=50):
        """Output of a process started with stdout=PIPE, text=True, up to the line holding
        `marker` (or max_lines lines)."""
        lines = []
        for line in p.stdout:
            lines.append(line)
            if marker in line or len(lines) > max_lines:
                break
        return ''.join(lines)

    def kill(self, p, sig=signal.SIGKILL):
        try:
            os.killpg(p.pid, sig)
        except ProcessLookupError:
            pass

    def stop_all(self, grace=3.0):
        for p in self.procs:
            if p.poll() is None:
                self.kill(p, signal.SIGINT)
        deadline = time.time() + grace
        for p in self.procs:
            try:
                p.wait(timeout=max(0.1, deadline - time.time()))
            except subprocess.TimeoutExpired:
                pass
        for p in self.procs:
            self.kill(p, signal.SIGKILL)  # the whole group, stragglers included
            try:
                p.wait(timeout=2)
            except subprocess.TimeoutExpired:
                pass


_counter = [0]


@pytest.fixture(autouse=True, scope='session')
def _no_stale_fastdds_shm():
    """Before any test starts a participant: what killed processes left in /dev/shm (an empty
    port file there makes every participant that opens it hang in its creation)."""
    from dpso_experiments.shm import clean_stale_fastdds_shm
    clean_stale_fastdds_shm()


@pytest.fixture
def ros_env():
    """Environment for child ROS processes: own domain, localhost discovery."""
    _counter[0] += 1
    env = dict(os.environ)
    env['ROS_DOMAIN_ID'] = str(_domain_id(_counter[0]))
    env['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
    env['PYTHONUNBUFFERED'] = '1'
    return env


@pytest.fixture
def processes(ros_env):
    from dpso_experiments.shm import clean_stale_fastdds_shm
    clean_stale_fastdds_shm()   # what killed processes of earlier tests left in /dev/shm
    procs = Processes(ros_env)
    yield procs
    procs.stop_all()


@pytest.fixture
def python():
    return sys.executable
