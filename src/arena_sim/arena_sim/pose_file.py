"""The simulator's ground-truth log: every control step's true poses, written by the simulator
itself (as Gazebo or Webots record their state), so that nobody has to receive a message per
step to draw a run. No ROS.

Format: a flat little-endian float64 stream of rows [sim time s, wall time s (the host's
monotonic clock), x_0, y_0, theta_0, ..., x_{n-1}, y_{n-1}, theta_{n-1}] (m, m, rad; arena
frame), preceded by one header row [MAGIC, n, 0, ...] of the same width. A restarted simulator
appends a new header and a new time base. Rows go to disk in blocks through a
BackgroundWriter, so a step costs a list append.
"""
import numpy as np

from dpso_common.background import BlockFile

MAGIC = -1.0e300        # a header row starts with this (no time is negative)
BLOCK = 64              # rows buffered before a write is handed to the writer


class PoseFileWriter:
    def __init__(self, path, n, writer):
        self.n = int(n)
        self.width = 2 + 3 * self.n
        self.file = BlockFile(path, writer, BLOCK)
        head = np.zeros(self.width)
        head[0], head[1] = MAGIC, self.n
        self.file.add(head.astype('<f8').tobytes())

    def add(self, sim_time, wall_time, poses):
        row = np.empty(self.width)
        row[0], row[1] = sim_time, wall_time
        row[2:] = np.asarray(poses, dtype=float).reshape(-1)
        self.file.add(row.astype('<f8').tobytes())

    def flush(self):
        self.file.flush()


def read(path):
    """[(t (T,) [s], wall (T,) [s], poses (T, n, 3))] per time base in the file (a restarted
    simulator starts a new one); [] if the file is missing. A torn row (the simulator killed
    mid-write) is dropped."""
    try:
        raw = np.fromfile(path, dtype='<f8')
    except OSError:
        return []
    heads = np.flatnonzero(raw == MAGIC)
    if raw.size and (heads.size == 0 or heads[0] != 0):
        raise ValueError(f'{path}: not a pose log (no header)')
    out = []
    for i, end in zip(heads, list(heads[1:]) + [raw.size]):
        n = int(raw[i + 1])
        width = 2 + 3 * n
        count = (end - i) // width
        block = raw[i:i + count * width].reshape(count, width)[1:]
        if len(block) and n > 0:
            out.append((block[:, 0].copy(), block[:, 1].copy(),
                        block[:, 2:].reshape(-1, n, 3).copy()))
    return out
