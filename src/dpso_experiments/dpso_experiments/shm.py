"""Fast DDS shared-memory files in /dev/shm that processes killed with SIGKILL leave behind:
removed when stale (clean_stale_fastdds_shm), held while a run restarts such processes
(PortReservation).

A live Fast DDS participant holds a lock on each of its segments' and ports' `<name>_el` file;
a file whose lock can be taken belongs to a dead process (the rule of Fast DDS's own `fastdds
shm clean`), unless it is young: a participant creates the file before it locks it, and a
cleaner that came in between (another run starting at the same moment) would delete the port
it goes on listening on, so that it never hears anything again. Files of live processes are
never touched. An empty segment or port file (no `_el` lock file, or one nobody holds) is a
dead process's too: one killed between creating the file and sizing it. Fast DDS waits for
such a file to be initialised, forever: a participant that came to open it hung in its
creation (seen here after a 50-robot run's stop, in the suite's 32-participant test).
"""
import collections
import fcntl
import os
import re
import time

SHM = '/dev/shm'
MIN_AGE = 60.0      # [s] a lock file younger than this is left alone, free or not


def clean_stale_fastdds_shm(shm_dir=SHM, min_age=MIN_AGE, now=None):
    """Returns the number of stale segments and ports removed."""
    now = time.time() if now is None else now
    try:
        names = os.listdir(shm_dir)
    except OSError:
        return 0
    removed = 0
    for f in names:
        if not f.startswith('fastrtps_'):
            continue
        try:
            st = os.stat(os.path.join(shm_dir, f))
        except OSError:
            continue                      # gone meanwhile (removed with its segment)
        if now - st.st_mtime < min_age:
            continue                      # perhaps created a moment ago, not yet locked
        if f.endswith('_el'):
            base = f[:-3]                 # a lock file: stale if nobody holds it
        elif st.st_size == 0:
            base = f                      # empty: its creator died before sizing it
        else:
            continue
        fd = _dead_lock(os.path.join(shm_dir, base + '_el'))
        if fd is None or (fd < 0 and base != f):
            continue                      # held by a live process (or gone meanwhile)
        for victim in (base, base + '_el', f'sem.{base}_mutex'):
            try:
                os.unlink(os.path.join(shm_dir, victim))
            except OSError:
                pass
        if fd >= 0:
            os.close(fd)
        removed += 1
    return removed


def _dead_lock(lock):
    """The lock file `lock` taken (its fd: its owner is dead), -1 where there is none, None
    where a live process holds it."""
    try:
        fd = os.open(lock, os.O_RDONLY)
    except FileNotFoundError:
        return -1
    except OSError:
        return None
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except OSError:
        os.close(fd)
        return None
    return fd


_PORT = re.compile(r'^fastrtps_port(\d+)_el$')
MAX_HELD = 64       # ports a run holds at most (a domain has 250; a participant takes 2)


def domain_ports(domain_id):
    """The port numbers of a DDS domain (RTPS 9.6.1.1: 7400 + 250 d + offset + 2 p), which
    Fast DDS's shared-memory ports take too."""
    lo = 7400 + 250 * int(domain_id)
    return range(lo, lo + 250)


class PortReservation:
    """Keeps a restarted process off the ports of one just killed in its domain.

    A process killed while its listener was between two messages leaves a port that the
    live ones still write to; Fast DDS 2.14 gives the next process that asks the same port
    number, and the others' messages to it go to the dead copy (eProsima/Fast-DDS#5053). In
    this project's tests, of 150 processes started one after another as the one before was
    killed, 15 were first heard after more than 1 s (the others' watchdogs noticed), and 2
    of 90 not within 10 s. hold_free() takes the lock of every port of the domain
    that no live process holds, as a live listener does, so that the next process takes a
    port nobody has written to; with that, none of 150 took more than 1 s. It holds at most
    `limit` ports, letting the oldest go (a domain has 250 port numbers). A process that
    asks for a held port logs Fast DDS's "Failed init_port ...: open_and_lock_file failed"
    and takes the next one."""

    def __init__(self, domain_id, shm_dir=SHM, limit=MAX_HELD):
        self.ports = domain_ports(domain_id)
        self.shm_dir, self.limit = shm_dir, limit
        self.held = collections.OrderedDict()       # port -> fd of its locked _el file

    def hold_free(self):
        """Lock the domain's ports that nobody holds; returns those newly held."""
        try:
            names = os.listdir(self.shm_dir)
        except OSError:
            return []
        new = []
        ports = sorted(int(m.group(1)) for m in map(_PORT.match, names) if m)
        for port in ports:
            if port not in self.ports or port in self.held:
                continue
            try:
                fd = os.open(os.path.join(self.shm_dir, f'fastrtps_port{port}_el'), os.O_RDONLY)
            except OSError:
                continue
            try:
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except OSError:
                os.close(fd)              # a live process listens on it
                continue
            self.held[port] = fd
            new.append(port)
        while len(self.held) > self.limit:
            os.close(self.held.popitem(last=False)[1])
        return new

    def release(self):
        for fd in self.held.values():
            os.close(fd)
        self.held.clear()
