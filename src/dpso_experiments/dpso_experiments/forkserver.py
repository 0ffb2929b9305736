"""scripts/run's children forked from one process that imported their code once.

A node's Python process spends 0.4 to 0.7 s of CPU importing numpy, rclpy and its own modules
before it does anything; a 10-robot run starts twelve at once on two cores, and that is most of
its start-up. The fork server (`python -m dpso_experiments.forkserver EXE...`) imports the entry
points of the console scripts EXE once, then forks a child from itself for every request. Each
child is a process of its own, as a fresh interpreter would be: its own pid, session and process
group (killpg reaches it), its own log on stdout and stderr, and its own rclpy context and DDS
participant, made after the fork (the server initialises nothing of ROS). It runs its script's
entry point with its own argv and exits with its exit code.

Children are forked twice, so that they are reparented to the run (a child subreaper,
`ForkServer` sets it), which waits for them as for any child of its own (`Forked`).

Before serving, the server also does what every node would otherwise do once after the fork
(`warm`): it loads the C type support of every message and service class imported (rclpy loads
it, and the rosidl parser with it, on a node's first publisher of a type), imports numpy.random,
and fills inspect's module-by-file map (rclpy's logger looks its caller up on the first message).
A robot node's construction took 0.19 to 0.24 s of CPU without it, 0.08 s with it.

Protocol: a JSON line per request on stdin, {"argv": [...], "log": path, "name": str}; a JSON
line per answer on stdout, {"pid": N} or {"error": "..."}. EOF on stdin ends the server.
"""
import ctypes
import gc
import importlib
import importlib.metadata
import json
import os
import re
import signal
import subprocess
import sys
import time

from dpso_common.cpus import pin

PR_SET_NAME, PR_SET_CHILD_SUBREAPER = 15, 36
_EASY = re.compile(r"EASY-INSTALL-ENTRY-SCRIPT: '([^'=]+)==[^']*','([^']+)','([^']+)'")
_FROM = re.compile(r'^from ([\w.]+) import (\w+)$', re.M)
_entries = {}


def entry_point(exe):
    """The function a console script (an installed executable) runs, imported. ValueError for
    an executable that is no Python console script."""
    if exe not in _entries:
        try:
            with open(exe) as f:
                text = f.read(4096)
        except (OSError, UnicodeDecodeError) as e:
            raise ValueError(f'{exe}: {e}') from None
        m = _EASY.search(text)
        if m:
            dist, group, name = m.groups()
            eps = importlib.metadata.distribution(dist).entry_points
            ep = next((e for e in eps if e.group == group and e.name == name), None)
            if ep is None:
                raise ValueError(f'{exe}: no entry point {group}/{name} in {dist}')
            fn = ep.load()
        elif (m := _FROM.search(text)) and 'sys.exit(' in text:
            fn = getattr(importlib.import_module(m.group(1)), m.group(2))
        else:
            raise ValueError(f'{exe}: not a Python console script')
        _entries[exe] = fn
    return _entries[exe]


def warm():
    """Load, before any fork, what each child would load on its own: the type support of the
    message and service classes imported so far, numpy.random, inspect's module map. Nothing of
    ROS is initialised (no context, no DDS thread). Returns the classes made ready."""
    import inspect

    import numpy.random  # noqa: F401 - numpy loads it on first use; the nodes all use it
    from rclpy.type_support import check_for_type_support
    ready = 0
    for name, mod in list(sys.modules.items()):
        if not re.search(r'\.(msg|srv|action)$', name) or mod is None:
            continue
        for value in vars(mod).values():
            if isinstance(value, type) and hasattr(type(value), '__import_type_support__'):
                try:
                    check_for_type_support(value)
                    ready += 1
                except Exception:  # noqa: BLE001 - a type without support: the child reports it
                    pass
    inspect.getmodule(warm)        # walks sys.modules once, into a cache the children share
    return ready


def _libc():
    return ctypes.CDLL(None, use_errno=True)


def _become(req):
    """In the forked child (already a session of its own): the log on stdout and stderr, no
    stdin, the signal handling a fresh interpreter has, its name."""
    fd = os.open(req['log'], os.O_WRONLY | os.O_APPEND | os.O_CREAT, 0o644)
    os.dup2(fd, 1)
    os.dup2(fd, 2)
    os.close(fd)
    nul = os.open(os.devnull, os.O_RDONLY)
    os.dup2(nul, 0)
    os.close(nul)
    sys.stdin = open(os.devnull)
    signal.signal(signal.SIGINT, signal.default_int_handler)    # as Python starts it
    signal.signal(signal.SIGTERM, signal.SIG_DFL)
    try:
        _libc().prctl(PR_SET_NAME, req.get('name', 'node')[:15].encode(), 0, 0, 0)
    except (OSError, AttributeError):
        pass
    if req.get('cpus'):                 # before the node starts a thread: they all inherit it
        pin(0, req['cpus'])


def _answer(obj):
    sys.stdout.write(json.dumps(obj) + '\n')
    sys.stdout.flush()


def serve():
    """Answer requests until EOF (returns None); in a forked child, returns (entry, argv)."""
    for line in sys.stdin:
        try:
            req = json.loads(line)
            fn = entry_point(req['argv'][0])
        except (ValueError, KeyError, IndexError, TypeError, ImportError) as e:
            _answer({'error': repr(e)})
            continue
        r, w = os.pipe()
        mid = os.fork()
        if mid == 0:                       # the intermediate: fork the child, then go
            os.close(r)
            try:
                pid = os.fork()
            except OSError:
                os._exit(1)
            if pid == 0:
                # its own session before the run learns its pid: the run signals its group,
                # and a killpg before setsid() would find no group and be lost
                os.setsid()
                os.write(w, str(os.getpid()).encode())
                os.close(w)
                _become(req)
                return fn, list(req['argv'])
            os.close(w)                    # the child answers; EOF if it never does
            os._exit(0)
        os.close(w)
        with os.fdopen(r, 'rb') as f:
            got = f.read()
        os.waitpid(mid, 0)                 # gone: the child is the run's now
        _answer({'pid': int(got)} if got else {'error': 'fork failed'})
    return None


def main():
    signal.signal(signal.SIGINT, signal.SIG_IGN)    # the run stops its children itself
    for exe in sys.argv[1:]:
        try:
            entry_point(exe)
        except (ValueError, ImportError) as e:
            print(f'forkserver: {e}', file=sys.stderr)
    warm()
    gc.collect()
    gc.freeze()                            # imported once: shared, copy on write
    job = serve()
    if job is None:
        return 0
    fn, sys.argv = job
    return fn()


class Forked:
    """A forked child, as subprocess.Popen's poll, wait and returncode see it (the run is its
    subreaper, so it waits for it)."""

    def __init__(self, pid):
        self.pid, self.returncode = pid, None

    def poll(self):
        if self.returncode is None:
            try:
                pid, status = os.waitpid(self.pid, os.WNOHANG)
            except ChildProcessError:          # reaped elsewhere: its code is lost
                self.returncode = 255
            else:
                if pid:
                    self.returncode = os.waitstatus_to_exitcode(status)
        return self.returncode

    def wait(self, timeout=None):
        end = None if timeout is None else time.monotonic() + timeout
        while self.poll() is None:
            if end is not None and time.monotonic() >= end:
                raise subprocess.TimeoutExpired(f'pid {self.pid}', timeout)
            time.sleep(0.01)
        return self.returncode


class ForkServer:
    """The run's side: starts the server (which imports `preload`'s entry points at once, while
    the run sets up) and asks it for children. spawn() returns None where it cannot fork one
    (a dead server, an executable that is no console script): start that child as before."""

    def __init__(self, env, preload, log_path):
        if _libc().prctl(PR_SET_CHILD_SUBREAPER, 1, 0, 0, 0) != 0:
            raise OSError(ctypes.get_errno(), 'PR_SET_CHILD_SUBREAPER')
        with open(log_path, 'a') as log:
            self.proc = subprocess.Popen(
                [sys.executable, '-m', 'dpso_experiments.forkserver', *preload], env=env,
                stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=log, text=True,
                start_new_session=True)

    def spawn(self, argv, log_path, name, cpus=None):
        """A forked child running argv (its log: log_path); cpus: the CPU ids it and its
        threads run on (None: any)."""
        if self.proc.poll() is not None:
            return None
        try:
            self.proc.stdin.write(json.dumps({'argv': argv, 'log': log_path, 'name': name,
                                              'cpus': cpus}) + '\n')
            self.proc.stdin.flush()
            got = json.loads(self.proc.stdout.readline() or '{}')
        except (OSError, ValueError):
            return None
        return Forked(got['pid']) if 'pid' in got else None

    def close(self):
        try:
            self.proc.stdin.close()
            self.proc.wait(timeout=2.0)
        except (OSError, subprocess.TimeoutExpired):
            self.proc.kill()
            self.proc.wait()


if __name__ == '__main__':
    sys.exit(main())
