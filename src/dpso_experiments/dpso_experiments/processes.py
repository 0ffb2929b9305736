"""Child processes of a distributed run: each in its own process group, each with its own log,
all ended on stop (SIGINT, then SIGKILL to the whole group). An optional prefix puts a command
before each child's own (scripts/run --prefix: e.g. on another host, in a network namespace).
With a fork server (forkserver.py; not with a prefix) a console script's child is forked from it
instead of started as a fresh interpreter."""
import os
import shlex
import signal
import subprocess
import time
from dataclasses import dataclass

from dpso_common.cpus import pin


NODES = (('arena_sim', 'arena_sim'), ('relpos_emulator', 'relpos_emulator'),
         ('dpso_robot', 'robot'))       # (package, executable) of a run's nodes


def executable(pkg, exe):
    """The installed executable exe of ROS package pkg."""
    from ament_index_python.packages import get_package_prefix
    return os.path.join(get_package_prefix(pkg), 'lib', pkg, exe)


@dataclass
class Child:
    name: str
    argv: list
    log_path: str
    proc: subprocess.Popen = None    # or forkserver.Forked
    restarts: int = 0
    cpus: list = None                # the CPUs it runs on (run_nodes.robot_cpus), None: any


def prefix_argv(prefix, name):
    """The words of prefix with {name} replaced by the child's name. The prefix must exec the
    command (ip netns exec, nice, taskset do), so that the child's pid is the command's and a
    signal to its process group reaches it. ValueError for a prefix that does not parse."""
    try:
        return [w.format(name=name) for w in shlex.split(prefix)]
    except (ValueError, KeyError, IndexError) as e:
        raise ValueError(f'prefix {prefix!r}: {e!r} (shell words; the only field is '
                         '{name})') from None


class ProcessGroup:
    def __init__(self, env, log_dir, prefix='', forks=None):
        self.env = env
        self.forks = None if prefix else forks    # a forkserver.ForkServer, or None
        self.prefix = prefix      # shell words, '{name}' = the child's name (prefix_argv)
        self.log_dir = log_dir
        self.children = {}
        self.on_start = None      # called with no argument after every start
        self.settle = 0.0         # [s] of wall time stop() waits first: what the children have
        #                           just sent reaches every reader (e.g. a bag recorder)
        os.makedirs(log_dir, exist_ok=True)

    def start(self, name, argv, cpus=None):
        """Start child `name` (again: with its first argv and CPUs). cpus: the CPU ids it
        may run on (its threads inherit them), None: any."""
        child = self.children.get(name) or Child(
            name, prefix_argv(self.prefix, name) + list(argv),
            os.path.join(self.log_dir, name + '.log'), cpus=cpus)
        child.proc = self.forks and self.forks.spawn(child.argv, child.log_path, name,
                                                     child.cpus)
        if child.proc is None:
            with open(child.log_path, 'a') as log:
                child.proc = subprocess.Popen(child.argv, env=self.env, stdout=log,
                                              stderr=subprocess.STDOUT,
                                              stdin=subprocess.DEVNULL, start_new_session=True)
            if child.cpus:          # before the interpreter is up: no thread of its own yet
                pin(child.proc.pid, child.cpus)
        self.children[name] = child
        if self.on_start is not None:
            self.on_start()
        return child

    def note(self, name, line):
        """Append a line to a child's log (e.g. why it was restarted)."""
        with open(self.children[name].log_path, 'a') as f:
            f.write(line + '\n')

    def restart(self, name):
        child = self.children[name]
        child.restarts += 1
        return self.start(name, child.argv)

    def exited(self):
        """Children that have ended: [(name, return code)]."""
        return [(c.name, c.proc.returncode) for c in self.children.values()
                if c.proc is not None and c.proc.poll() is not None]

    def kill(self, name, sig=signal.SIGKILL):
        c = self.children[name]
        if c.proc is not None and c.proc.poll() is None:
            try:
                os.killpg(c.proc.pid, sig)
            except ProcessLookupError:
                pass

    def stop(self, names=None, grace=5.0):
        names = list(self.children) if names is None else list(names)
        if self.settle and names:
            time.sleep(self.settle)
        for n in names:
            self.kill(n, signal.SIGINT)
        deadline = time.monotonic() + grace
        for n in names:
            p = self.children[n].proc
            try:
                p.wait(timeout=max(0.05, deadline - time.monotonic()))
            except subprocess.TimeoutExpired:
                pass
        for n in names:
            c = self.children[n]
            try:
                os.killpg(c.proc.pid, signal.SIGKILL)   # stragglers of the group too
            except (ProcessLookupError, PermissionError):
                pass
            try:
                c.proc.wait(timeout=2.0)
            except subprocess.TimeoutExpired:
                pass
        for n in names:
            del self.children[n]
