"""Counts per reason kept in a JSON file: rejected input, for every node and the monitor
(docs/DRIVER.md), and the lockstep's breaks (the simulator's and each robot's). No ROS."""
import json
import time

from .background import LatestWrite
from .files import write_json_atomic


class CountLog:
    """Counts per reason, kept in a JSON file under `key` (written atomically at most every
    `period` wall seconds while counts change, and by write(); loaded again on start, so a
    restarted process goes on counting). path None: counts in memory only. writer: a
    background.BackgroundWriter that does the writes off the caller's thread, the newest only
    (None: the caller's). A write that fails (a full disk) is counted in write_errors, never
    raised."""
    key = 'counts'

    def __init__(self, path=None, period=1.0, writer=None, **extra):
        self._time = time.monotonic
        self.path = path
        self.period = float(period)
        self.writer = writer
        self._latest = None if writer is None else LatestWrite(writer, self._write)
        self.extra = extra
        self.counts = {}
        self._dirty = False
        self._written = 0.0
        self.load_error = None
        self.write_errors = 0
        self.last_write_error = ''
        if path:
            try:
                with open(path) as f:
                    self.counts = {str(k): int(v) for k, v in json.load(f)[self.key].items()}
            except FileNotFoundError:
                pass
            except (OSError, ValueError, KeyError, TypeError, AttributeError) as e:
                self.load_error = f'{path}: {e}'

    def count(self, reason, n=1):
        self.counts[reason] = self.counts.get(reason, 0) + int(n)
        self._dirty = True
        if self._time() - self._written >= self.period:
            self.write()

    def maybe_write(self):
        """Write pending counts once `period` has passed since the last write (call it from a
        timer: counts that stop changing still reach the file)."""
        if self._dirty and self._time() - self._written >= self.period:
            self.write()

    @property
    def total(self):
        return int(sum(self.counts.values()))

    def write(self, force=False):
        if not self.path or not (force or self._dirty):
            return
        doc = dict(self.extra, **{self.key: dict(sorted(self.counts.items()))}, total=self.total)
        self._dirty = False
        self._written = self._time()
        if self._latest is not None:
            self._latest.submit(doc)        # a newer doc replaces one still waiting
        else:
            self._write(doc)

    def close(self):
        """Last write, and wait for it (on shutdown)."""
        self.write(force=True)
        if self.writer is not None:
            self.writer.flush()

    def _write(self, doc):
        try:
            write_json_atomic(self.path, doc)
        except (OSError, ValueError) as e:
            self.write_errors += 1
            self.last_write_error = f'{self.path}: {e}'
            self._dirty = True      # try again at the next write


class RejectionLog(CountLog):
    """Rejected input per reason: {..., "rejected": {reason: count}, "total": n}."""
    key = 'rejected'


class LockstepLog(CountLog):
    """The lockstep's breaks, each of which makes a run differ from its seed's (the engine's)
    run: {..., "lockstep": {reason: count}, "total": n}. The simulator counts 'silenced' (a
    robot not waited for any more after step_timeout), 'started_without' (robots missing at
    startup_timeout), 'started_without_obstacles' and 'started_without_relpos' (the obstacles or
    the relative-positioning emulator it was told to wait for missing then); a robot counts
    'wait_timed_out' (a segment end that went on without the relative positions or particle
    bests it waits for, after lockstep_wait)."""
    key = 'lockstep'
    REASONS = ('silenced', 'started_without', 'started_without_obstacles',
               'started_without_relpos', 'wait_timed_out')      # summary.json has each
