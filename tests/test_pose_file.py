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


def test_a_runs_step_walls_and_stalls_come_from_its_pose_file(tmp_path):
    """The wall time of each simulated step, from the first after step 0 (start-up is not a
    step), and what the slow ones hold: 100 steps of 1 ms and two stalls of 10 ms hold
    2 x 9 ms of the 120 ms beyond the median."""
    from dpso_experiments.pose_log import PoseLog, stalls
    walls = [50.0, 60.0]                        # step 0 at start-up, step 1 ten seconds later
    for k in range(102):
        walls.append(walls[-1] + (0.010 if k in (30, 70) else 0.001))
    rows = [(0.064 * k, w, np.zeros((2, 3))) for k, w in enumerate(walls)]
    bw = BackgroundWriter()
    write(tmp_path / 'learn.f64', 2, rows, bw)
    bw.close()
    w = PoseLog(str(tmp_path)).step_walls('learn')
    assert len(w) == 102 and np.isclose(w.sum(), 0.120)
    med, n, share = stalls(w)
    assert np.isclose(med, 0.001) and n == 2 and np.isclose(share, 0.018 / 0.120)
    assert PoseLog(str(tmp_path)).step_walls('team') is None
