"""Where a run's robot processes run (scripts/run, the launch file and the echo bench place them
alike): robot r on CPU r mod N of the N CPUs this process may use, each of its threads with it.

A robot's middleware thread wakes its executor thread for every message it receives; on one
core that is no cross-core wake-up, and the scheduler does not move the two apart. On a 2-core
machine the 10-robot echo bench ran 10 to 27 % faster pinned, the learning run about 7 %
(README, "What the ROS path costs here")."""
import os


def robot_cpu(r, allowed=None):
    """The CPU of robot r: the (r mod N)-th of `allowed` (default: this process's affinity)."""
    cpus = sorted(os.sched_getaffinity(0) if allowed is None else allowed)
    return cpus[int(r) % len(cpus)]


def pin(pid, cpus):
    """Process pid (0: this one), and every thread it starts from now on, runs on `cpus`.
    Returns whether it could (a process gone, a CPU taken away: it runs where it was)."""
    try:
        os.sched_setaffinity(pid, cpus)
        return True
    except OSError:
        return False
