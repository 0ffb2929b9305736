"""The simulator's ground-truth pose log (arena_sim.pose_file): what is written is read back
exactly, a restarted simulator starts a new time base, a torn last row is dropped."""
import numpy as np

from arena_sim.pose_file import PoseFileWriter, read
from dpso_common.background import BackgroundWriter


def write(path, n, rows, writer):
    f = PoseFileWriter(str(path), n, writer)
    for t, wall, poses in rows:
        f.add(t, wall, poses)
    f.flush()


def test_rows_come_back_exactly_and_restarts_start_a_new_time_base(tmp_path):
    rng = np.random.default_rng(0)
    path = tmp_path / 'poses' / 'learn.f64'
    first = [(0.064 * k, 100.0 + k, rng.uniform(-1, 4, (3, 3))) for k in range(150)]
    second = [(0.064 * k, 200.0 + k, rng.uniform(-1, 4, (3, 3))) for k in range(10)]
    w = BackgroundWriter()
    write(path, 3, first, w)
    write(path, 3, second, w)              # the simulator restarted: sim time starts again
    w.close()
    bases = read(str(path))
    assert len(bases) == 2
    for (t, wall, poses), rows in zip(bases, (first, second)):
        assert np.array_equal(t, [r[0] for r in rows])
        assert np.array_equal(wall, [r[1] for r in rows])
        assert np.array_equal(poses, np.array([r[2] for r in rows]))


def test_a_torn_last_row_is_dropped_and_a_missing_file_is_empty(tmp_path):
    path = tmp_path / 'p.f64'
    w = BackgroundWriter()
    write(path, 2, [(0.0, 1.0, np.zeros((2, 3))), (0.064, 1.1, np.ones((2, 3)))], w)
    w.close()
    with open(path, 'ab') as f:
        f.write(np.arange(5, dtype='<f8').tobytes())     # killed mid-write
    (t, _, poses), = read(str(path))
    assert np.array_equal(t, [0.0, 0.064]) and np.array_equal(poses[1], np.ones((2, 3)))
    assert read(str(tmp_path / 'missing.f64')) == []
