"""The compiled kernels (arena_sim.kernels) give the numpy code's numbers bit for bit: readings,
poses and encoder speeds of crowded arenas (contacts, sensors inside other robots' rings),
with posts, robots leaving and coming back, both IR models."""
import numpy as np
import pytest

from arena_sim import kernels
from arena_sim.world import Arenas, WorldConfig

pytest.importorskip('numba', reason='numba is optional; without it there is no kernel to check')


def bits(a):
    return np.ascontiguousarray(a).view(np.int64)


@pytest.mark.parametrize('ir_model,bumper', [('linear', 0.06), ('khepera3', 0.065)])
def test_compiled_arenas_give_the_numpy_numbers(ir_model, bumper):
    A, n, steps = 3, 8, 400
    cfg = WorldConfig(n_robots=n, arena_size=1.0, ir_model=ir_model, bumper_radius=bumper)
    plain = Arenas(cfg, [np.random.default_rng(s) for s in range(A)])
    fast = Arenas(cfg, [np.random.default_rng(s) for s in range(A)], compiled=True)
    assert fast.ir.kernels is not None and plain.ir.kernels is None
    post = [(0.5, 0.5, 0.08)]
    for w in (plain, fast):
        w.set_obstacles(1, post, np.random.default_rng(3))
    crng = np.random.default_rng(9)
    inside = 0
    for k in range(steps):
        rp, rf = plain.ir_readings(), fast.ir_readings()
        assert np.array_equal(bits(rp), bits(rf)), f'step {k}'
        inside += int((rf >= 0.999).sum())
        cmd = crng.uniform(-0.3, 0.3, (A, n, 2)) + 0.1
        plain.step(cmd)
        fast.step(cmd)
        if k in (100, 250):                   # a robot leaves, later comes back
            for w in (plain, fast):
                w.set_active(2, 5, k == 250)
        if k == 180:
            for w in (plain, fast):
                w.teleport_random(0, 1, np.random.default_rng(k))
    assert np.array_equal(bits(plain.poses()), bits(fast.poses()))
    assert np.array_equal(bits(plain.wheel_speeds()), bits(fast.wheel_speeds()))
    assert inside > 0, 'the run never put a sensor against a robot, post or wall'


def test_overlapping_robots_and_a_sensor_inside_a_ring_read_the_same():
    """Poses that put sensors inside another robot's contact ring (q < 0: d = 0) and on the
    walls' faces."""
    cfg = WorldConfig(n_robots=4, ir_noise=0.0)
    poses = np.array([[[1.0, 1.0, 0.0], [1.1, 1.0, np.pi], [1.0, 1.13, 1.0],
                       [0.06, 2.94, 2.0]]])
    plain = Arenas(cfg, [np.random.default_rng(0)], poses=poses)
    fast = Arenas(cfg, [np.random.default_rng(0)], poses=poses, compiled=True)
    rp, rf = plain.ir_readings(), fast.ir_readings()
    assert np.array_equal(bits(rp), bits(rf))
    assert rf[0, 0, 3] == 1.0 and rf[0, 1, 3] == 1.0       # forward sensors inside each other


def test_numba_off_by_environment(monkeypatch):
    monkeypatch.setattr(kernels, '_loaded', None)
    monkeypatch.setenv('DPSO_NUMBA', '0')
    w = Arenas(WorldConfig(n_robots=2), [np.random.default_rng(0)], compiled=True)
    assert w.ir.kernels is None
    monkeypatch.setattr(kernels, '_loaded', None)
    monkeypatch.delenv('DPSO_NUMBA')
    assert kernels.load() is not None


def test_one_run_of_the_papers_length_pays_for_the_kernels(monkeypatch):
    """A single 10-robot learning run of 50 iterations saves more than loading the kernels
    costs (about 8 s against under 1 s here), so it runs compiled, not only the batches; a
    one-robot run of one iteration does not pay for them."""
    from dpso_experiments import protocol
    monkeypatch.setattr(kernels, '_loaded', None)
    monkeypatch.delenv('DPSO_NUMBA', raising=False)

    def steps(robots, iterations):
        evals = protocol.evaluation_plan(robots, robots, iterations, 5)[0]
        return evals * (30.0 + 3.0) / 0.064
    assert kernels.worth(steps(10, 50), 10)
    assert not kernels.worth(steps(1, 1), 1)


_LOAD_AND_STEP = """
import numpy as np
from arena_sim.world import Arenas, WorldConfig
w = Arenas(WorldConfig(n_robots=4), [np.random.default_rng(0)], compiled=True)
assert w.ir.kernels is not None
w.step(np.full((1, 4, 2), 0.1))
w.ir_readings()
"""


def test_a_second_process_loads_the_kernels_from_the_cache(tmp_path):
    """What the first process compiled, every later one loads: it adds nothing to the cache
    (a kernel whose cache entry never matched was compiled again in each process, about 1 s
    of CPU, and the cache grew by one entry a process)."""
    import os
    import subprocess
    import sys
    env = dict(os.environ, NUMBA_CACHE_DIR=str(tmp_path), DPSO_NUMBA='1')

    def files():
        return sorted(p.name for p in tmp_path.rglob('*') if p.is_file())

    subprocess.run([sys.executable, '-c', _LOAD_AND_STEP], env=env, check=True, timeout=300)
    first = files()
    assert sum(f.endswith('.nbc') for f in first) >= 5      # every kernel was cached
    subprocess.run([sys.executable, '-c', _LOAD_AND_STEP], env=env, check=True, timeout=300)
    assert files() == first


def _numbers(out):
    if isinstance(out, dict):
        return {k: _numbers(v) for k, v in out.items() if 'wall' not in k}
    if isinstance(out, list):
        return [_numbers(v) for v in out]
    return out


@pytest.mark.parametrize('extra', [dict(neighborhood='model_b', radius=0.8),
                                   dict(neighborhood='model_a', ir_model='khepera3',
                                        bumper_radius=0.065, shuffle='random_walk',
                                        occlusion=True)])
def test_engine_runs_compiled_or_not_give_the_same_results(monkeypatch, extra):
    """A learning run with its end protocol, two seeds batched: every number of the results
    (history, evaluations, selection, final tests) is the same with the kernels as without."""
    from dpso_experiments.engine import RunConfig, run_batch
    cfgs = [RunConfig(seed=s, iterations=2, eval_seconds=3.0, final_select_repeats=1,
                      final_test_repeats=2, **extra) for s in (1, 2)]
    out = {}
    for flag in ('0', '1'):
        monkeypatch.setenv('DPSO_NUMBA', flag)
        monkeypatch.setattr(kernels, '_loaded', None)
        out[flag] = _numbers(run_batch(cfgs))
    assert kernels._loaded                   # the second pass did run compiled
    assert out['0'] == out['1']


def test_a_world_that_switches_to_the_kernels_mid_run_keeps_the_numpy_numbers(monkeypatch):
    """The simulator node's way (compiled:=true): the kernels load on a thread while the world
    steps with numpy, and it switches to them between two steps; readings and poses stay those
    of a world that never switches, bit for bit, before and after."""
    from arena_sim.world import World
    monkeypatch.setattr(kernels, '_loaded', None)       # loaded afresh, as in a new node
    monkeypatch.delenv('DPSO_NUMBA', raising=False)
    cfg = WorldConfig(n_robots=10, arena_size=1.5)
    plain, fast = World(cfg, np.random.default_rng(4)), World(cfg, np.random.default_rng(4))
    crng = np.random.default_rng(5)
    load = kernels.BackgroundLoad(fast)
    switched, k = None, 0
    while switched is None or k < switched + 300:
        assert k < 100000, 'the kernels never loaded'
        assert np.array_equal(bits(plain.ir_readings()), bits(fast.ir_readings())), f'step {k}'
        cmd = crng.uniform(-0.3, 0.3, (10, 2)) + 0.1
        plain.step(cmd)
        fast.step(cmd)
        assert np.array_equal(bits(plain.raw_poses()), bits(fast.raw_poses())), f'step {k}'
        if switched is None and load.poll() is not None:
            assert load.ok is True and fast.ir.kernels is not None
            switched = k
        k += 1
    assert switched > 10, switched          # numpy steps went on while they loaded
    assert plain.ir.kernels is None and fast._kernels is not None
