"""Removes Fast DDS shared-memory files left in /dev/shm by processes that were killed.

A live Fast DDS participant holds a lock on each of its segments' and ports' `<name>_el` file;
a file whose lock can be taken belongs to a dead process (the rule of Fast DDS's own `fastdds
shm clean`), unless it is young: a participant creates the file before it locks it, and a
cleaner that came in between (another run starting at the same moment) would delete the port
it goes on listening on, so that it never hears anything again. Files of live processes are
never touched.
"""
import fcntl
import os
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
        if not (f.startswith('fastrtps_') and f.endswith('_el')):
            continue
        lock = os.path.join(shm_dir, f)
        try:
            if now - os.stat(lock).st_mtime < min_age:
                continue                  # perhaps created a moment ago, not yet locked
            fd = os.open(lock, os.O_RDONLY)
        except OSError:
            continue
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            os.close(fd)
            continue                      # held: a live process owns it
        base = f[:-3]
        for victim in (base, lock, os.path.join(shm_dir, f'sem.{base}_mutex')):
            try:
                os.unlink(victim if os.path.isabs(victim) else os.path.join(shm_dir, victim))
            except OSError:
                pass
        os.close(fd)
        removed += 1
    return removed
