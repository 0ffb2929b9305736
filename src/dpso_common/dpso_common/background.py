"""File writes off a node's control path: one worker thread runs the writes handed to it, in
order. A write that fails (a full disk, a removed directory) is counted and remembered, never
raised; when more than `max_pending` writes wait, the oldest is dropped and counted. No ROS."""
import collections
import csv
import os
import threading


class BackgroundWriter:
    def __init__(self, max_pending=10000):
        self.max_pending = int(max_pending)
        self.errors = 0            # writes that raised OSError / ValueError
        self.dropped = 0           # writes dropped because too many were waiting
        self.last_error = ''
        self._jobs = collections.deque()
        self._cv = threading.Condition()
        self._busy = False
        self._closed = False
        self._thread = threading.Thread(target=self._run, name='background-writer', daemon=True)
        self._thread.start()

    def submit(self, fn, *args):
        """Run fn(*args) on the worker thread."""
        with self._cv:
            if self._closed:
                return
            if len(self._jobs) >= self.max_pending:
                self._jobs.popleft()
                self.dropped += 1
            self._jobs.append((fn, args))
            self._cv.notify()

    def flush(self, timeout=5.0):
        """Wait until every submitted write has run (True) or timeout passed (False)."""
        with self._cv:
            return self._cv.wait_for(lambda: not self._jobs and not self._busy, timeout)

    def close(self, timeout=5.0):
        self.flush(timeout)
        with self._cv:
            self._closed = True
            self._cv.notify_all()
        self._thread.join(timeout)

    def _run(self):
        while True:
            with self._cv:
                self._cv.wait_for(lambda: self._jobs or self._closed)
                if not self._jobs:
                    return
                fn, args = self._jobs.popleft()
                self._busy = True
            try:
                fn(*args)
            except (OSError, ValueError) as e:
                with self._cv:
                    self.errors += 1
                    self.last_error = f'{type(e).__name__}: {e}'
            finally:
                with self._cv:
                    self._busy = False
                    self._cv.notify_all()


class LatestWrite:
    """A write of which only the newest matters (a checkpoint, a counts file), through a
    BackgroundWriter: while one waits in its queue, a newer one takes its place, so a caller
    faster than the disk (fsyncs under load) never builds a backlog that a stop must wait for.
    fn(*args) runs on the writer's thread with the newest args submitted."""

    def __init__(self, writer, fn):
        self.writer, self.fn = writer, fn
        self._lock = threading.Lock()
        self._pending = None            # the newest args not yet written (a tuple), or None

    def submit(self, *args):
        with self._lock:
            queued = self._pending is not None
            self._pending = args
        if not queued:
            self.writer.submit(self._run)

    def _run(self):
        with self._lock:
            args, self._pending = self._pending, None
        if args is not None:
            self.fn(*args)


class BlockFile:
    """Bytes appended to a binary file through a BackgroundWriter, in blocks: add() costs a
    list append; every `block` pieces (and on flush()) one write is handed to the writer."""

    def __init__(self, path, writer, block=256):
        self.path, self.writer, self.block = path, writer, int(block)
        os.makedirs(os.path.dirname(os.path.abspath(path)), exist_ok=True)
        self.parts = []

    def add(self, data):
        self.parts.append(data)
        if len(self.parts) >= self.block:
            self.flush()

    def flush(self):
        if self.parts:
            data, self.parts = b''.join(self.parts), []
            self.writer.submit(self._append, data)

    def _append(self, data):
        with open(self.path, 'ab') as f:
            f.write(data)


class CsvLog:
    """Rows appended to a CSV file through a BackgroundWriter (opened on first write; a failed
    open or write is counted by the writer, and the next row tries again)."""

    def __init__(self, path, header, writer):
        self.path, self.writer, self._f = path, writer, None
        self._header = None if os.path.exists(path) else header

    def write(self, row):
        self.writer.submit(self._write, list(row))

    def _write(self, row):
        if self._f is None:
            self._f = open(self.path, 'a', newline='')
        w = csv.writer(self._f)
        try:
            if self._header is not None:
                w.writerow(self._header)
                self._header = None
            w.writerow(row)
            self._f.flush()
        except OSError:
            try:
                self._f.close()   # reopen next time (e.g. space freed)
            except OSError:
                pass
            self._f = None
            raise

    def close(self):
        def _close():
            if self._f is not None:
                self._f.close()
                self._f = None
        self.writer.submit(_close)
